"""Build script for the dynsim_ros ament_python package."""

from glob import glob
import os
import sys

from setuptools import find_packages, setup

# The plant registry (dynsim_ros.models.MODELS) names the plant executables:
# read from the source tree, so adding a plant needs no line here.
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from dynsim_ros.models import MODELS  # noqa: E402, I100
from dynsim_ros.nodes.entry import MAINS  # noqa: E402
from dynsim_ros.settings.plant import executable  # noqa: E402

package_name = 'dynsim_ros'

# The node executables (and record) start in dynsim_ros.nodes.entry, which installs the
# stop-signal handlers before the heavy imports (doc/scenario.md, "Stopping").
console_scripts = [
    'simulate = dynsim_ros.cli.simulate:main',
    'loop = dynsim_ros.cli.loop:main',
    'report = dynsim_ros.cli.report:main',
    'advise = dynsim_ros.cli.advise:main',
    'campaign = dynsim_ros.cli.campaign:main',
] + [
    f'{name} = dynsim_ros.nodes.entry:main_{name}'
    for name in list(MAINS) + [executable(plant) for plant in MODELS]
]

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.xml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='dynsim_ros developers',
    maintainer_email='dev@dynsim-ros.invalid',
    description='Real-time simulated plants, sensors and controllers for ROS 2.',
    license='Apache-2.0',
    tests_require=['pytest'],
    # The pytest plugin (dynsim_ros.testing.plugin): the dynsim_loop fixture in any test
    # file, no conftest needed.
    entry_points={'console_scripts': console_scripts,
                  'pytest11': ['dynsim_ros = dynsim_ros.testing.plugin']},
)
