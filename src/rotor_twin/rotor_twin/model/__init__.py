"""rotor_twin.model."""
