"""Running an evolved CPG on a real servo-driven walker over a serial link (extra: ``hardware``).

`calibration` maps joint angles to servo pulses, `protocols` turns pulses into the bytes of a
servo board, `host` integrates the CPG and joints in real time, `stream` paces and sends frames.
"""
