"""rotor_twin.nodes: the ROS 2 node set (thin rclpy shells over the library).

DDS discovery stays on this machine unless the user says otherwise: importing this
package (before any node calls ``rclpy.init``) defaults
``ROS_AUTOMATIC_DISCOVERY_RANGE`` to ``LOCALHOST``. Set it yourself (e.g. ``SUBNET``)
to run the twin across a robot network.
"""

import os

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
