"""rotor_twin.signals."""
