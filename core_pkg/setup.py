from setuptools import find_packages, setup

package_name = 'core_pkg'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # Table 1, read by core_pkg.model.quadrotor_model (and installed as a parameter file below)
    package_data={package_name: ['model/quadrotor_model.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'README.md']),
        ('share/' + package_name + '/config', ['core_pkg/model/quadrotor_model.yaml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='Quadrotor NMPC maintainers',
    maintainer_email='maintainers@quadrotor-nmpc.dev',
    description='Shared core of the quadrotor packages: model, geometry, parameter schemas, '
                'health policies (no ROS) and the ROS glue of the nodes.',
    license='Apache-2.0',
)
