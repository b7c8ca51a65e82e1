"""rotor_twin.analysis."""
