"""rotor_twin.faults."""
