<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rotor_twin</name>
  <version>0.1.0</version>
  <description>Digital twin of rotating machinery with malfunctions (rub, crack, oil whirl): finite-element rotor, Newmark/Craig-Bampton, harmonic balance, ROS 2 node set.</description>
  <maintainer email="maintainers@rotor-twin.org">rotor_twin developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rotor_twin_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <!-- numba's compiler back end: the dense-solve kernels register LAPACK symbols in it -->
  <exec_depend>python3-llvmlite</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- MCAP bags: writer/reader (mcap), ROS 2 decoding of foreign types (mcap-ros2-support),
       chunk compression (zstandard, lz4); rosdep has no keys for the first two: pip -->
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>python3-mcap-ros2-support</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>python3-lz4</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- parameter studies: Dask distributed (workers, scheduler), Parquet result stores -->
  <exec_depend>python3-distributed</exec_depend>
  <exec_depend>python3-pyarrow</exec_depend>
  <!-- the Foxglove bridge node: foxglove-sdk from PyPI (no rosdep key) -->
  <exec_depend>python3-foxglove-sdk</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
