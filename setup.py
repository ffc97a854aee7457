"""Build script for the dynsim_ros ament_python package."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'dynsim_ros'

PLANTS = ('tank', 'two_tank', 'table', 'aircraft_pitch', 'lti')

console_scripts = [
    'simulate = dynsim_ros.cli.simulate:main',
    'sensor = dynsim_ros.nodes.sensor_node:main',
    'controller = dynsim_ros.nodes.controller_node:main',
    'loop = dynsim_ros.cli.loop:main',
    'signal = dynsim_ros.nodes.signal_node:main',
] + [
    f'{plant}_plant = dynsim_ros.nodes.plant_node:main_{plant}' for plant in PLANTS
]

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='dynsim_ros developers',
    maintainer_email='dev@dynsim-ros.invalid',
    description='Real-time simulated plants, sensors and controllers for ROS 2.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={'console_scripts': console_scripts},
)
