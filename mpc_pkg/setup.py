from glob import glob

from setuptools import find_packages, setup

package_name = 'mpc_pkg'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # the HPIPM driver's C source: compiled at run time into the solver cache (hpipm_qp.py)
    package_data={package_name: ['hpipm_qp.c']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='Quadrotor NMPC maintainers',
    maintainer_email='maintainers@quadrotor-nmpc.dev',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'nmpc_controller = mpc_pkg.nmpc_node:main',
    ]},
)
