"""jnd: perceptual image metrics and lux from Python.

Daly's Visible Differences Predictor (``vdp``), the animation quality metric (``aqm``),
EXR files as dicts of named layers (``read_exr``, ``write_exr``) and illuminance at sensor
points of a glTF scene (``lux``), computed by jnd's Rust library: the same answers as the
``jnd`` command, bit for bit. Luminance is in cd/m², illuminance in lux, angles in degrees
of visual angle.
"""

from ._jnd import THRESHOLD_1JND, __version__, aqm, lux, read_exr, vdp, write_exr

__all__ = ["THRESHOLD_1JND", "__version__", "aqm", "lux", "read_exr", "vdp", "write_exr"]
