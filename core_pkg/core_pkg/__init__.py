"""The shared core of the quadrotor packages: the model (Eq. (5), Table 1, frames), geometry
(occupancy grid, distance transform, obstacle map, segment test), parameter schemas, health
policies and marker geometry, all without rclpy; and ``ros_io``, the ROS glue every node uses."""
