"""Build script for the fwds_sim ament_python package (colcon runs it)."""

from setuptools import find_packages, setup

PACKAGE = "fwds_sim"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    # The marker lets ament_index find the package; package.xml is installed beside it.
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="fwds maintainers",
    maintainer_email="fwds@example.com",
    description="See package.xml.",
    license="Apache-2.0",
    entry_points={"console_scripts": [
        "car = fwds_sim.car_node:main",
        "leader_driver = fwds_sim.leader_node:main",
        "link = fwds_sim.link_node:main",
    ]},
)
