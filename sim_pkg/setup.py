from glob import glob

from setuptools import find_packages, setup

package_name = 'sim_pkg'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'README.md']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/worlds', glob('worlds/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='Quadrotor NMPC maintainers',
    maintainer_email='maintainers@quadrotor-nmpc.dev',
    description='Quadrotor simulator node, worlds, bag tools and flight plots.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'quadrotor_sim = sim_pkg.sim.quadrotor_sim_node:main',
            'bag_record = sim_pkg.bag.record_node:main',
            'bag_play = sim_pkg.bag.play_node:main',
            'plot_run = sim_pkg.analysis.plot_run:main',
        ],
    },
)
