"""quadrotor_sim with a ray-cast LiDAR in lockstep, as a real process over DDS: each cloud is the
one the rclpy-free sensor computes for the published state (noise included) in the world as its
events moved it, sim_status names it and its sensor origin, and without a map no map_cloud is
published (map_count 0)."""
import numpy as np
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

DT = 0.05
OFFSET = [0.1, 0.0, 0.05]       # sensor in base_link (FLU) [m]


def stamp_of(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def test_lockstep_lidar_cloud_and_sensor_origin(ros_node, procs):
    from msgs_pkg.msg import RotorThrust, SimStatus
    from nav_msgs.msg import Odometry
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from ros_processes import spin_until
    from sensor_msgs.msg import PointCloud2
    from core_pkg.model.frames import quaternion_to_matrix
    from core_pkg import schema
    from core_pkg.ros_io.odometry import odometry_state
    from core_pkg.ros_io.point_cloud import cloud_to_xyz
    from sim_pkg.sim.sensor_params import sensor_from_params
    from sim_pkg.sim.sim_params import SimParameters
    from sim_pkg.sim.worlds import load_world
    from sim_pkg.sim.worlds.events import WorldEvents, parse_world_events
    from std_msgs.msg import Header

    params = {'world': 'paper_obstacles', 'clock_mode': 'lockstep', 'sensor_model': 'lidar',
              'sensor_offset': OFFSET, 'sensor_rpy': [0.0, 0.1, 0.3], 'publish_map': False,
              'obstacles_rate': 5.0, 'cloud_range_noise': 0.02, 'cloud_dropout': 0.1,
              'cloud_outlier_fraction': 0.01, 'disturbance_seed': 4,
              'world_events': [0.6, 0.0, 0.0, 0.0, 30.0]}      # the first sphere leaves at step 12
    sim = procs('sim_pkg', 'quadrotor_sim', params=params)
    odoms, clouds, status, maps = {}, {}, {}, []
    pub = ros_node.create_publisher(RotorThrust, 'rotor_thrusts', 10)
    hover = 0.8 * 9.81 / 4

    def on_odom(msg):
        k = round(stamp_of(msg) * 1e-9 / DT)
        if k in odoms:
            return      # step 0 is re-announced until the first command
        odoms[k] = msg
        tilt = 0.02 if k < 10 else 0.0          # a little pitch, so the attitude matters
        pub.publish(RotorThrust(header=Header(stamp=msg.header.stamp, frame_id='base_link'),
                                thrust=[hover + tilt, hover, hover - tilt, hover]))

    ros_node.create_subscription(Odometry, 'odom', on_odom, 10)
    ros_node.create_subscription(PointCloud2, 'obstacles',
                                 lambda m: clouds.setdefault(stamp_of(m), m), 10)
    ros_node.create_subscription(SimStatus, 'sim_status',
                                 lambda m: status.setdefault(m.step, m), 50)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    ros_node.create_subscription(PointCloud2, 'map_cloud', maps.append, latched)
    assert spin_until(ros_node, lambda: len(status) > 30 and len(clouds) >= 7,
                      timeout=60.0), sim.output()

    world = load_world('paper_obstacles')
    sphere = world.obstacles[0]
    events = WorldEvents(parse_world_events(params['world_events'], world))
    sensor = sensor_from_params(schema.build(SimParameters, params), ground=True)
    checked, on_sphere = 0, {}
    for k in sorted(status)[:30]:
        s = status[k]
        assert s.map_count == 0 and s.obstacles_count == k // 4 + 1
        assert stamp_of(s) == k * 50_000_000
        cloud_stamp = s.obstacles_stamp.sec * 1_000_000_000 + s.obstacles_stamp.nanosec
        assert cloud_stamp == (k // 4) * 4 * 50_000_000          # the cloud of step 4 (k // 4)
        if k % 4 or cloud_stamp not in clouds:
            continue
        # the cloud is what the sensor sees from the state published at that step (in the world
        # as its events have changed it by then)
        events.apply_due(world, k * DT)
        scan = sensor.scan(world, odometry_state(odoms[k]).x, k)
        origin = np.array([s.sensor_origin.x, s.sensor_origin.y, s.sensor_origin.z])
        assert origin == pytest.approx(scan.origin, abs=1e-9)
        p, q = odoms[k].pose.pose.position, odoms[k].pose.pose.orientation
        expected = np.array([p.x, p.y, p.z]) + quaternion_to_matrix([q.x, q.y, q.z, q.w]) @ OFFSET
        assert origin == pytest.approx(expected, abs=1e-9)
        pts = cloud_to_xyz(clouds[cloud_stamp])
        assert clouds[cloud_stamp].header.frame_id == 'map'
        assert pts.shape == scan.points.shape and 1000 < len(pts) < 16 * 900
        assert np.abs(pts - scan.points).max() < 1e-4          # float32 in the message
        on_sphere[k] = int(np.sum(np.abs(sphere.signed_distance(pts)) < 0.1))
        checked += 1
    assert checked >= 5
    assert all(n > 100 for k, n in on_sphere.items() if k < 12), on_sphere
    assert all(n < 5 for k, n in on_sphere.items() if k >= 12), on_sphere   # outliers only
    assert any(abs(odoms[k].pose.pose.orientation.y) > 1e-3 for k in odoms)   # it did tilt
    assert maps == []                                    # no map published, ever
    assert 'map_cloud:' not in sim.output()
