"""rotor_twin.reduction."""
