from glob import glob

from setuptools import find_packages, setup

package_name = 'grasp_common'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', sorted(glob('../../config/*.yaml'))),
        ('share/' + package_name + '/config/trials', sorted(glob('../../config/trials/*.yaml'))),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='reach-and-grasp maintainers',
    maintainer_email='maintainers@example.org',
    description='Shared pure building blocks: time laws, hand and arm models, config lookup, rclpy helpers.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'ros2w = grasp_common.ros2w:main',
            'grasp-urdf = grasp_common.urdf:main',
        ],
    },
)
