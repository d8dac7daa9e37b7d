from glob import glob

from setuptools import find_packages, setup

package_name = 'xytable_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.py')),
        ('share/' + package_name + '/sweeps', glob('sweeps/*.yaml')),
        ('share/' + package_name + '/scenarios', glob('scenarios/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='xytable developers',
    maintainer_email='dev@xytable.invalid',
    description='The xytable project command: scenarios, parameter files, running the node graph, reproduce and bench.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'fault_injector = xytable_bringup.graph.fault_injector_node:main',
            'rig_container = xytable_bringup.graph.rig_container:main',
        ],
    },
)
