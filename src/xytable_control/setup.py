from glob import glob

from setuptools import find_packages, setup

package_name = 'xytable_control'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='xytable developers',
    maintainer_email='dev@xytable.invalid',
    description='Kalman prediction, Slotine-Li adaptive extended friction compensation and the circle/ellipse trajectory of eq. (8).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'controller_node = xytable_control.controller_node:main',
            'trajectory_node = xytable_control.trajectory_node:main',
            'identify_node = xytable_control.identify_node:main',
            'frf_node = xytable_control.identify_node:frf_main'
        ],
    },
)
