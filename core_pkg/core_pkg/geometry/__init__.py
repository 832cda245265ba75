"""Voxel geometry without ROS: occupancy grid, Euclidean distance transform, the obstacle map
built from clouds, the segment test; shared by the planner and the NMPC."""
