"""pinospine: planar rigid and articulated bounding quadrupeds on Pinocchio.

Does an articulated spine make a fast-bounding quadruped cheaper to run than a rigid back?
The public API speaks the thesis coordinates of CONVENTIONS §1 (SI units, radians,
counter-clockwise positive); the conventions are ``docs/conventions.md`` in the repository.
"""

from .constraints import PhysicalLimits, physical_limits
from .coordinates import COORDINATES, FEET, JOINTS
from .decision import decision_bounds, decision_names, default_seed
from .errors import ImpulseError, ModelError, PinospineError
from .fixed_point_table import FixedPointTable
from .fixed_points import FixedPoint, solve_fixed_point
from .gait import GaitResult, Violation, evaluate_gait, load_gait, reevaluate
from .geometry_derivatives import GeometryDerivatives, geometry_derivatives
from .live_playback import play
from .models import GRAVITY, QuadrupedModel, TransitionImpulses, load_model, model_from_urdf_string
from .phase_derivatives import FixedPointDerivatives, fixed_point_derivatives
from .phases import EVENTS, PHASES, Event, Trajectory, find_event, simulate_phase
from .refinement import Refinement, refine_gait
from .refinement_pass import refine_store
from .report import report
from .robots import derive_model
from .search import SearchResult, search_gait
from .seeding import SeedResult, constructive_seed
from .store import ResultStore
from .stride_gradients import stride_gradients
from .sweep import SweepReport, sweep
from .transition_derivatives import TransitionDerivatives, transition_derivatives

__version__ = "0.1.0"

__all__ = [
    "COORDINATES",
    "SeedResult",
    "constructive_seed",
    "EVENTS",
    "Event",
    "find_event",
    "ResultStore",
    "SearchResult",
    "SweepReport",
    "search_gait",
    "sweep",
    "Refinement",
    "refine_gait",
    "refine_store",
    "report",
    "derive_model",
    "PhysicalLimits",
    "physical_limits",
    "GaitResult",
    "Violation",
    "decision_bounds",
    "decision_names",
    "default_seed",
    "evaluate_gait",
    "load_gait",
    "reevaluate",
    "play",
    "FixedPoint",
    "FixedPointTable",
    "PHASES",
    "Trajectory",
    "simulate_phase",
    "solve_fixed_point",
    "fixed_point_derivatives",
    "stride_gradients",
    "geometry_derivatives",
    "GeometryDerivatives",
    "transition_derivatives",
    "TransitionDerivatives",
    "FixedPointDerivatives",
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
