"""Hardware layer: device interfaces in µm and degrees, real drivers (SmarAct
MCS ASCII over pyserial), and the simulated rig behind the same protocol."""
