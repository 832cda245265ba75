"""The simulator's obstacle sensors, without ROS: exact ray casting against the worlds
(``ray_cast``), the LiDAR and depth-camera ray patterns (``scan_pattern``), the cloud's noise
(``cloud_noise``) and the sensor on the vehicle (``range_sensor``). Frame: map (ENU), metres."""
