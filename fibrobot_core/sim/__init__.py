"""The simulator: generated fiber scenes with ground truth, and the simulated
rig (MCS units and a Navitar behind in-process ``mcssim://`` and ``navsim://``
lines that this package registers with pyserial, cameras that render the
scene, a handling model).  It sits above the hardware layer: the devices
never import it."""
