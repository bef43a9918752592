"""The cloth engine: collision fields (§5.1), the panel-based cloth solver (§5.2) and the
progressive layered draper (Algorithm 1)."""

from .field import CollisionField, FieldConfig
from .solver import ClothConfig, ClothSolver, PlaneHolds, SimulationResult, simulate

__all__ = ["ClothConfig", "ClothSolver", "CollisionField", "FieldConfig", "PlaneHolds", "SimulationResult",
           "simulate"]
