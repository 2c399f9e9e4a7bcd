"""ament_python build of trajset_ros (also installable with plain pip)."""

import os
from glob import glob

from setuptools import find_packages, setup

PACKAGE_NAME = "trajset_ros"

setup(
    name=PACKAGE_NAME,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE_NAME, f"{PACKAGE_NAME}.*"]),
    package_data={PACKAGE_NAME: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE_NAME}"]),
        (f"share/{PACKAGE_NAME}", ["package.xml"]),
        (f"share/{PACKAGE_NAME}/config", glob("config/*.yaml") + glob("config/*.xml")),
        (f"share/{PACKAGE_NAME}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE_NAME}/msg_defs", [p for p in glob("msg_defs/*") if os.path.isfile(p)]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="trajset_ros developers",
    maintainer_email="trajset@example.com",
    description="Scene-specific anchor trajectory sets for motion forecasting (AV2) in ROS 2.",
    license="MIT",
    python_requires=">=3.10",
    entry_points={
        "console_scripts": [
            "trajset = trajset_ros.cli.main:main",
            "trajset_node = trajset_ros.node:main",
            "trajset_lifecycle_node = trajset_ros.node:lifecycle_main",
        ],
    },
)
