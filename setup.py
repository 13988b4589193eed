# catkin_python_setup() reads this: the Python package hfsd (python/hfsd) in the devel space,
# where dynamic_reconfigure also generates hfsd.cfg and CMake builds the extension hfsd._hfsd.
# Not for pip: the extension is built by the package's CMake (see README, "Use from Python").
from setuptools import setup
from catkin_pkg.python_setup import generate_distutils_setup

setup(**generate_distutils_setup(packages=["hfsd"], package_dir={"": "python"}))
