from setuptools import find_packages, setup

package_name = 'sim_backend'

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
    description='Simulation backend: arm and hand dynamics, cylinder contact, sim time and lockstep on the hardware topics.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_backend_node = sim_backend.node:main'
        ],
    },
)
