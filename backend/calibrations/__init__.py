"""MVC calibrations: a patient's maximum-contraction trial on a device, run by the device's runtime."""
