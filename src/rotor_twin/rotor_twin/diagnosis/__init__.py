"""rotor_twin.diagnosis."""
