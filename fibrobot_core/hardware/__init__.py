"""Hardware layer: device interfaces in µm and degrees and the real drivers
(SmarAct MCS ASCII and the Navitar register protocol over pyserial, GenICam
cameras).  A driver knows its transport only, a URL for ``serial_for_url``;
the simulator (:mod:`fibrobot_core.sim`) sits above and hands in its lines."""
