"""rotor_twin.cli."""
