"""Severity estimation: fault parameters (rub, crack, unbalance) with intervals, fitted to
the order vectors of a recording (docs/studies.md)."""

from rotor_twin.estimation.orders import OrderVectors, order_vectors, order_vectors_from_windows
from rotor_twin.estimation.severity import Estimate, estimate_fault, estimate_unbalance

__all__ = ["Estimate", "OrderVectors", "estimate_fault", "estimate_unbalance", "order_vectors",
           "order_vectors_from_windows"]
