"""Independent physics reference for the pinospine test suite.

The reference is derived from the model formulas in ``docs/conventions.md`` alone
(symbolic Lagrangian mechanics with sympy); it never reads pinospine's source.
"""

from .lagrange import MODEL_NAMES, ReferenceModel, get_model

__all__ = ["MODEL_NAMES", "ReferenceModel", "get_model"]
