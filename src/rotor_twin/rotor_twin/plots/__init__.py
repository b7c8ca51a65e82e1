"""rotor_twin.plots."""
