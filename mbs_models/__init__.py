"""Exudyn builders of the I-AUV swarm: bodies, joints, grasps, hydrostatic and hydrodynamic loads.

This package knows Exudyn and physics, nothing of control: controllers attach to the item
numbers that :func:`build_system` returns. Submodules: ``arm`` (Table 6 kinematics),
``hydro_coefficients`` (coefficients from geometry), ``hydrodynamics`` (Fossen loads in Exudyn),
``system`` (the assembled model).
"""

__all__ = ["Model", "build_system"]


def __getattr__(name):
    # lazy: importing the kinematics alone must not load the whole builder
    if name in __all__:
        from mbs_models import system
        return getattr(system, name)
    raise AttributeError(name)
