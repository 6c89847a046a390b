"""Loading a :class:`~pinospine.models.QuadrupedModel`: the built-in URDFs, the models derived
from real quadrupeds (:mod:`pinospine.robots`), a URDF file or URDF text; built-in and derived
models cached. Re-exported by :mod:`pinospine.models` (``from pinospine.models import
load_model``), which imports this module after defining the class.
"""

from __future__ import annotations

from pathlib import Path

from .errors import ModelError
from .models import GRAVITY, QuadrupedModel
from .torque_mapping import with_torque_mapping
from .urdf_reading import BUILTIN_MODELS, read_urdf, urdf_path


def _load_urdf(path: Path, name: str) -> QuadrupedModel:
    try:
        text = path.read_text()
    except OSError as exc:
        raise ModelError(f"model: cannot read URDF file {str(path)!r}: {exc.strerror or exc}") from exc
    return model_from_urdf_string(text, name=name, source=str(path))


def model_from_urdf_string(xml: str, name: str = "custom", source: str = "<string>") -> QuadrupedModel:
    """Build a :class:`QuadrupedModel` from URDF text with the pinospine joint/frame names."""
    pm, visual = read_urdf(xml, source, GRAVITY)
    return QuadrupedModel(pm, name=name, source=source, visual_model=visual)


_CACHE: dict[str, QuadrupedModel] = {}


def load_model(model: str | Path = "rigid", torque_mapping: str = "physical") -> QuadrupedModel:
    """Load a planar quadruped.

    Parameters
    ----------
    model : str or path
        ``"rigid"`` (5 bodies, 7 coordinates) or ``"articulated"`` (6 bodies, spine joint, 8
        coordinates), the name of a model derived from a real quadruped (``"solo12"``,
        ``"solo12_spine"``, ...: :func:`pinospine.robots.model_names`, docs/robots.md), or the
        path of a URDF with the same joint and frame names (the kind is ``"articulated"`` when it
        has a ``spine`` joint).
    torque_mapping : {"physical", "dissertation"}
        How joint torques and impulses act (:func:`with_torque_mapping`); ``"dissertation"``
        is Appendix B's non-physical mapping.

    Returns
    -------
    QuadrupedModel
        Built-in and derived models are cached: repeated loads return the same object.
    """
    if torque_mapping != "physical":
        return with_torque_mapping(load_model(model), torque_mapping)
    if isinstance(model, QuadrupedModel):
        return model
    if isinstance(model, str) and model in BUILTIN_MODELS:
        if model not in _CACHE:
            _CACHE[model] = _load_urdf(urdf_path(model), model)
        return _CACHE[model]
    if isinstance(model, str) and not model.lower().endswith(".urdf"):
        from .robots import derived_urdf, parse_name

        if parse_name(model) is not None:  # a model derived from an example-robot-data quadruped (docs/robots.md)
            if model not in _CACHE:
                text, source = derived_urdf(model)
                _CACHE[model] = model_from_urdf_string(text, name=model, source=source)
            return _CACHE[model]
    if isinstance(model, str | Path):
        path = Path(model)
        if path.suffix.lower() == ".urdf" or path.exists():
            if path.is_dir():
                raise ModelError(f"model: {str(path)!r} is a directory, not a URDF file")
            if not path.is_file():
                raise ModelError(f"model: URDF file {str(path)!r} does not exist")
            return _load_urdf(path, path.stem)
    raise ModelError(f"model must be one of {', '.join(map(repr, BUILTIN_MODELS))} or the path of a URDF "
                     f"file, or a derived robot model such as 'solo12' (pinospine models list); got {model!r}")
