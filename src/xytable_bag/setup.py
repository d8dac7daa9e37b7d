from glob import glob

from setuptools import find_packages, setup

package_name = 'xytable_bag'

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
    description='Recording of every topic of the rig to rosbag2 MCAP bags, bag repair after a crash, and replay.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder_node = xytable_bag.recorder_node:main',
            'replay_node = xytable_bag.replay_node:main',
            'live_node = xytable_bag.live_node:main',
        ],
    },
)
