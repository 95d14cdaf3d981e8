"""Device adapters: real or recorded devices run by the ordinary :class:`devices.node.DeviceNode`.

- ``replay``: a recorded session (canonical CSV) and/or a raw sEMG recording (.npy) played back in real
  time as a live device (``python -m devices.adapters.replay``);
- ``lsl``: sEMG from an amplifier on Lab Streaming Layer (``LslEmgSource``, composable into any model) and
  a standalone EMG-amplifier device (``python -m devices.adapters.lsl``);
- ``template``: the skeleton to copy for new hardware (``HardwareLink`` + a loopback link);
- ``still``: the still 1-DOF arm of the EMG-only devices; ``cli``: the command-line plumbing they share.
"""
