"""rotor_twin.io."""
