from glob import glob

from setuptools import find_packages, setup

package_name = 'xytable_hw_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/config/plants', glob('config/plants/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='xytable developers',
    maintainer_email='dev@xytable.invalid',
    description='Hardware emulation of the XY-table rig (the Appendix model of de Jager): encoder counts out, DA counts in, friction, torque ripple, quantization, sample clock, amplifier safety.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_node = xytable_hw_sim.sim_node:main',
            'emulated_board = xytable_hw_sim.board:main'
        ],
    },
)
