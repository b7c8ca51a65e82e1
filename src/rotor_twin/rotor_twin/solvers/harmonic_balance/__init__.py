"""Harmonic balance on the fault DOFs: receptance condensation, AFT, Newton,
continuation and Floquet stability (docs/harmonic-balance.md)."""
