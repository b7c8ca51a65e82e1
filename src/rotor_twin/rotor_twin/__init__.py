"""rotor_twin: a digital twin of rotating machinery with malfunctions.

The numerics (``model``, ``faults``, ``reduction``, ``solvers``, ``analysis``,
``signals``, ``diagnosis``) import no ROS; ``nodes`` are thin rclpy shells. The layers and
the one home of each concept: docs/architecture.md (checked by tests/test_architecture.py).
All quantities inside are SI (m, kg, s, rad, N).
"""

__version__ = "0.1.0"
