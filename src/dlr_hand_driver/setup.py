from setuptools import find_packages, setup

package_name = 'dlr_hand_driver'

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
    maintainer='reach-and-grasp maintainers',
    maintainer_email='maintainers@example.org',
    description='DLR-HIT-Hand II driver: cubic joint trajectories under joint-space PD torque control.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'dlr_hand_driver_node = dlr_hand_driver.node:main'
        ],
    },
)
