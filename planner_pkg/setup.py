import sys
from glob import glob

from setuptools import Extension, find_packages, setup
from setuptools.command.build_ext import build_ext

package_name = 'planner_pkg'


class OptionalBuildExt(build_ext):
    """Build the line-of-sight kernel if a C compiler and the Python headers are there;
    otherwise log it and install the package without it (pure-Python line of sight)."""

    def run(self):
        try:
            super().run()
        except Exception as e:  # no compiler at all (setuptools/distutils raise various types)
            self._skip(e)

    def build_extension(self, ext):
        try:
            super().build_extension(ext)
        except Exception as e:  # compiler or headers missing, compile error
            self._skip(e)

    @staticmethod
    def _skip(e):
        print(f'planner_pkg: compiled line-of-sight kernel not built ({e}); '
              'the pure-Python line of sight will be used', file=sys.stderr)


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    # -ffp-contract=off: no fused multiply-add, so the kernels' floats equal Python's
    ext_modules=[Extension(f'planner_pkg.{name}', [f'planner_pkg/{name}.c'],
                           depends=['planner_pkg/_los_walk.h'],
                           extra_compile_args=['-O2', '-ffp-contract=off'])
                 for name in ('_los', '_lts')],
    cmdclass={'build_ext': OptionalBuildExt},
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
        'hlt_planner = planner_pkg.hlt_planner_node:main',
        'lifecycle_manager = planner_pkg.lifecycle_manager_node:main',
    ]},
)
