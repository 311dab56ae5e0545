"""Build script for the fwds_bringup ament_python package (colcon runs it)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "fwds_bringup"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    # package_data, not data_files, so importlib.resources (and Jinja2's PackageLoader) find
    # scenarios, configs and page templates in the package itself, in a plain and in a symlink
    # install alike.
    package_data={PACKAGE: ["scenario/shipped/*.yaml", "config/*.xml", "analysis/templates/*.j2",
                            "reproduction/templates/*.j2"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        # Also in share/: scripts/env.sh points FASTRTPS_DEFAULT_PROFILES_FILE at this copy.
        (f"share/{PACKAGE}/config", glob(f"{PACKAGE}/config/*.xml")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="fwds maintainers",
    maintainer_email="fwds@example.com",
    description="See package.xml.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["fwds = fwds_bringup.cli:main"]},
)
