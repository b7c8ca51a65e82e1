"""Packaging of rotor_twin (ament_python style, also installable with pip)."""

import glob
import os

from setuptools import find_packages, setup

package_name = "rotor_twin"
here = os.path.dirname(os.path.abspath(__file__))


def _rel(path):
    return os.path.relpath(path, here)


data_files = [
    ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
    ("share/" + package_name, ["package.xml"]),
]
# The repository's rotor/config files (repo root config/*.yaml), when reachable.
_config = sorted(glob.glob(os.path.join(here, "..", "..", "config", "*.yaml"))
                 + glob.glob(os.path.join(here, "..", "..", "config", "*.json")))
if _config:
    data_files.append(("share/" + package_name + "/config", [_rel(p) for p in _config]))

setup(
    name=package_name,
    version="0.1.0",
    # test/ is the repository's tests/ (a symlink): `colcon test` runs pytest here
    packages=find_packages(exclude=["test", "test.*", "tests", "tests.*"]),
    # the Fast DDS loopback profile, found beside rotor_twin/nodes/loopback.py at run time
    package_data={"rotor_twin.nodes": ["*.xml"]},
    data_files=data_files,
    python_requires=">=3.11",
    install_requires=[
        "numpy",
        "scipy",
        "numba",
        "matplotlib",
        "pyyaml",
        "tqdm",
        "mcap",
        "mcap-ros2-support",
        "zstandard",
        "lz4",
        "foxglove-sdk",
    ],
    zip_safe=False,
    # colcon runs pytest for packages that declare it as their test dependency
    tests_require=["pytest"],
    extras_require={"test": ["pytest"]},
    maintainer="rotor_twin developers",
    maintainer_email="maintainers@rotor-twin.org",
    description=(
        "Digital twin of rotating machinery with malfunctions (rub, crack, oil whirl): "
        "finite-element rotor, Newmark/Craig-Bampton, harmonic balance, ROS 2 node set."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "rotor-twin = rotor_twin.cli.main:main",
            "rotor-twin-integrator = rotor_twin.nodes.integrator:main",
            "rotor-twin-steady-state = rotor_twin.nodes.steady_state:main",
            "rotor-twin-comparator = rotor_twin.nodes.comparator:main",
            "rotor-twin-recorder = rotor_twin.nodes.recorder:main",
            "rotor-twin-foxglove-bridge = rotor_twin.nodes.foxglove_bridge:main",
            "rotor-twin-replay = rotor_twin.cli.main:replay_main",
            # the ROS names: `ros2 run rotor_twin integrator` (colcon installs these into
            # lib/rotor_twin, see setup.cfg)
            "integrator = rotor_twin.nodes.integrator:main",
            "steady_state = rotor_twin.nodes.steady_state:main",
            "comparator = rotor_twin.nodes.comparator:main",
            "recorder = rotor_twin.nodes.recorder:main",
            "foxglove_bridge = rotor_twin.nodes.foxglove_bridge:main",
            "replay = rotor_twin.cli.main:replay_main",
        ],
    },
)
