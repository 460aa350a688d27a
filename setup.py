"""Python package of ur5_block_sorter, installed by catkin_python_setup()."""
from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import setup

setup(**generate_distutils_setup(packages=["ur5_block_sorter"], package_dir={"": "src"}))
