"""Obstacle worlds of the simulator: primitives, voxel maps, the World and its loader.

Every coordinate is in the ROS ``map`` frame, REP-103 ENU, in metres. Pure numpy + PyYAML.
"""
from sim_pkg.sim.worlds.loader import builtin_world_names, load_world, read_3dmap
from sim_pkg.sim.worlds.primitives import Box, Cylinder, Sphere, WorldFormatError
from sim_pkg.sim.worlds.voxel_set import VoxelSet
from sim_pkg.sim.worlds.world import Obstacle, World

__all__ = ['Box', 'Cylinder', 'Obstacle', 'Sphere', 'VoxelSet', 'World', 'WorldFormatError',
           'builtin_world_names', 'load_world', 'read_3dmap']
