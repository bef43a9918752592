"""Bodies: Anny-based bodies with their rig, named presets, measurements."""

from .anny_adapter import PHENOTYPE_DEFAULTS, anny_model, local_change_labels, make_body
from .measurements import BODY_DENSITY, cross_section, girth, measure_body
from .presets import PRESETS, Preset, make_preset, preset

__all__ = [
    "PHENOTYPE_DEFAULTS", "anny_model", "local_change_labels", "make_body", "BODY_DENSITY",
    "cross_section", "girth", "measure_body", "PRESETS", "Preset", "make_preset", "preset",
]
