from glob import glob

from setuptools import find_packages, setup

package_name = 'payload_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.xml')),
        ('share/' + package_name + '/viewers', glob('viewers/*.json') + glob('viewers/*.rviz')),
        ('share/' + package_name + '/viewers/scripts', glob('viewers/scripts/*.ts')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Payload transport maintainers',
    maintainer_email='maintainers@payload-transport.invalid',
    description='Graph bring-up, in-process runner, bag recorder and analysis.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'fly = payload_bringup.fly:main',
            'analyze = payload_bringup.fly:analyze_main',
            'recorder_node = payload_bringup.recorder_node:main',
        ],
    },
)
