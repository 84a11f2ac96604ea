"""ament_python package set-up for i2c_ros (also a plain pip package)."""
from glob import glob

from setuptools import find_packages, setup

package_name = 'i2c_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    package_data={package_name: ['engines/models/*.xml',  # the toys' MJCF (i2c_ros.engines)
                                 'tasks/robots/models/*.xml']},  # MJCF robots
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    extras_require={
        'ray': ['ray>=2.9'],  # sweeps on a cluster: i2c-ros table1 --address
        'mujoco': ['mujoco==4.0.0'],  # MuJoCo as the plant (i2c_ros.engines)
    },
    zip_safe=False,
    maintainer='i2c_ros developers',
    maintainer_email='dev@i2c-ros.invalid',  # a placeholder, as in package.xml: set a real one
    description='Input inference for control (i2c) as a ROS 2 planner and simulator.',
    license='MIT',
    python_requires='>=3.10',
    entry_points={
        'console_scripts': [
            'i2c-ros = i2c_ros.cli:main',
            'planner_node = i2c_ros.ros.planner_node:main',
            'simulator_node = i2c_ros.ros.simulator_node:main',
            'executor_node = i2c_ros.ros.executor_node:main',
        ],
    },
)
