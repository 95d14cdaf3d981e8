"""The control runtime: binds a controller to a device over the bus (one process per device)."""
