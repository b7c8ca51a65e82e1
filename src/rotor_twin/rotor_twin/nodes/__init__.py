"""rotor_twin.nodes."""
