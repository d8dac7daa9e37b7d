from setuptools import find_packages, setup

package_name = 'xytable_hw_replay'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='xytable developers',
    maintainer_email='dev@xytable.invalid',
    description="A hardware kind that replays a recorded bag's encoder stream, open loop.",
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'replay_node = xytable_hw_replay.replay_node:main'
        ],
    },
)
