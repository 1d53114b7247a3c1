from setuptools import find_packages, setup

package_name = 'grasp_planner'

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
    description='Human-inspired cylindrical grasp planner (Cordella et al.): optimization library, node and grasp-plan CLI.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'grasp_planner_node = grasp_planner.node:main',
            'grasp-plan = grasp_planner.cli:main'
        ],
    },
)
