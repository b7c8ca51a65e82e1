"""rotor_twin.solvers."""
