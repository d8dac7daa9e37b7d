from glob import glob

from setuptools import find_packages, setup

package_name = 'xytable_common'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['fastdds_profile.xml', 'fastdds_localhost.xml']},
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
    description='Helpers shared by the xytable nodes.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [

        ],
    },
)
