"""Python package of ur5_block_sorter, installed by catkin_python_setup()."""
from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import find_packages, setup

# every subpackage (sim, vision, ...): an install space holds them all
setup(**generate_distutils_setup(packages=find_packages("src"), package_dir={"": "src"}))
