from setuptools import find_packages, setup

package_name = 'manus_driver'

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
    description='MIT-Manus arm driver: quintic straight-line reach under Cartesian PD torque control.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'manus_driver_node = manus_driver.node:main'
        ],
    },
)
