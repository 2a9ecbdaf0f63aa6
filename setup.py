from glob import glob

from setuptools import find_packages, setup

package_name = 'crb_stability'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.urdf')),
        ('share/' + package_name + '/launch', glob('launch/*.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='crb_stability developers',
    maintainer_email='crb-stability@example.com',
    description='Joint-by-joint stability monitor for the ABB CRB 15000 (GoFa) and other arms.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'sim_node = crb_stability.ros.sim_node:main',
            'monitor_node = crb_stability.ros.monitor_node:main',
            'bringup = crb_stability.ros.bringup:main',
            'stability_view = crb_stability.ros.view:main',
            'stability_report = crb_stability.design_report.cli:main',
            'stability_analyze = crb_stability.analyze.cli:main',
            'stability_fleet = crb_stability.analyze.fleet_cli:main',
        ],
    },
)
