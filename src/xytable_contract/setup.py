from setuptools import find_packages, setup

package_name = 'xytable_contract'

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
    description='The xytable hardware contract without ROS (topics, status codes, wire protocol).',
    license='Apache-2.0',
)
