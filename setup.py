import os
import xml.etree.ElementTree as ET
from glob import glob

from setuptools import find_packages, setup

package_name = "railpad_sim"
#: the version is written once, in package.xml (ROS needs it there as a literal)
VERSION = ET.parse(os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                "package.xml")).getroot().findtext("version").strip()
#: the same pin as railpad_sim.io.private_api.MCAP_ROS2_SUPPORTED (tested to agree)
MCAP_ROS2_SUPPORTED = ">=0.5,<0.7"

setup(
    name=package_name,
    version=VERSION,
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={package_name: ["data/*.csv", "data/vehicles/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        # the parameters, the features example, the Fast DDS loopback profile, the RViz config
        # and the Foxglove layout
        ("share/" + package_name + "/config",
         glob("config/*.yaml") + glob("config/*.xml") + glob("config/*.rviz")
         + glob("config/*.json")),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
    ],
    # the Python packages the code imports (the ROS 2 ones, rclpy and the message packages,
    # come from the ROS 2 installation or its PyPI wheels: package.xml and requirements.txt);
    # mcap-ros2-support pinned to the releases whose private encoder private_api.py uses
    install_requires=["setuptools", "numpy", "scipy", "pyyaml", "matplotlib", "mcap",
                      "mcap-ros2-support" + MCAP_ROS2_SUPPORTED, "numba"],
    zip_safe=True,
    maintainer="railpad_sim developers",
    maintainer_email="railpad-sim@example.com",
    description="Vertical railway track dynamics with nonlinear railpads, as a ROS 2 package",
    license="Apache-2.0",
    python_requires=">=3.10",
    extras_require={"test": ["pytest"]},
    entry_points={
        "console_scripts": [
            "railpad-sim = railpad_sim.cli.main:main",
            "track_node = railpad_sim.ros.track_node:main",
            "track_lifecycle_node = railpad_sim.ros.track_lifecycle:main",
            "sweep_node = railpad_sim.ros.sweep_node:main",
            "replay_node = railpad_sim.ros.replay_node:main",
        ],
    },
)
