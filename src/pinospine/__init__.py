"""pinospine: planar rigid and articulated bounding quadrupeds on Pinocchio.

Does an articulated spine make a fast-bounding quadruped cheaper to run than a rigid back?
The public API speaks the thesis coordinates of CONVENTIONS §1 (SI units, radians,
counter-clockwise positive).
"""

from .coordinates import COORDINATES, FEET, JOINTS
from .errors import ImpulseError, ModelError, PinospineError
from .models import GRAVITY, QuadrupedModel, TransitionImpulses, load_model, model_from_urdf_string

__version__ = "0.1.0"

__all__ = [
    "COORDINATES",
    "FEET",
    "GRAVITY",
    "JOINTS",
    "ImpulseError",
    "ModelError",
    "PinospineError",
    "QuadrupedModel",
    "TransitionImpulses",
    "load_model",
    "model_from_urdf_string",
    "__version__",
]
