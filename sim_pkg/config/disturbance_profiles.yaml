# Named disturbance profiles of sim_pkg/quadrotor_sim, selected with the parameter `disturbance`.
# Each profile lists only what differs from the defaults of
# sim_pkg.sim.disturbance_params.DisturbanceParameters (= calm, today's ideal world); every key
# is a parameter of its own (table in sim_pkg/README.md), and a parameter given explicitly
# (-p, a parameter file) wins over the profile. Units SI; wind in map (ENU).
# Coefficients (sim_pkg/README.md, "The plant"):
#   drag_parasitic [0.005, 0.005, 0.01] N s^2/m^2: RotorPy's Hummingbird (c_Dx, c_Dy, c_Dz);
#   drag_rotor [0.155, 0.155, 0] N s/m: RotorS Hummingbird rotor drag coefficient
#     8.06428e-5 N s/m per rad/s x 4 rotors x 479 rad/s (hover of Table 1's 0.8 kg with RotorS'
#     motor constant 8.54858e-6 N/(rad/s)^2); linear in the airspeed as in Faessler et al. 2018.
#   Dryden: MIL-F-8785C low altitude at h = 6 m (wind.mil_f_8785c_low_altitude), length
#     scales the default (43.1, 43.1, 6.0) m; light W20 = 15 kt = 7.72 m/s, moderate 30 kt.
#   Cross wind: perpendicular (to the left) of paper_obstacles' start -> goal line (0.8, 0.6).
calm: {}
breezy:
  description: steady 4 m/s cross wind with drag
  drag_parasitic: [0.005, 0.005, 0.01]
  drag_rotor: [0.155, 0.155, 0.0]
  wind_steady: [-2.4, 3.2, 0.0]
gusty:
  description: 2 m/s cross wind, light Dryden turbulence and three 1 - cos gusts of 2 m/s, drag
  drag_parasitic: [0.005, 0.005, 0.01]
  drag_rotor: [0.155, 0.155, 0.0]
  wind_steady: [-1.2, 1.6, 0.0]
  wind_turbulence_sigma: [1.489, 1.489, 0.772]
  wind_gust_amplitude: [-1.2, 1.6, 0.0, 1.2, -1.6, 0.0, -1.2, 1.6, 0.0]
  wind_gust_start: [4.0, 10.0, 16.0]
  wind_gust_duration: [3.0, 2.0, 4.0]
payload:
  description: +20 % mass (0.16 kg on Table 1's 0.8 kg) the controller does not know of
  payload_mass: 0.16
field:
  description: >-
    moderate Dryden turbulence on a 2 m/s cross wind, drag, 30 ms motors, +10 % mass, odometry
    and IMU noise
  payload_mass: 0.08
  motor_time_constant: 0.03
  drag_parasitic: [0.005, 0.005, 0.01]
  drag_rotor: [0.155, 0.155, 0.0]
  wind_steady: [-1.2, 1.6, 0.0]
  wind_turbulence_sigma: [2.979, 2.979, 1.543]
  odom_position_noise: 0.02
  odom_velocity_noise: 0.05
  odom_attitude_noise: 0.005
  odom_omega_noise: 0.01
  odom_position_bias_walk: 0.005
  odom_velocity_bias_walk: 0.005
  odom_attitude_bias_walk: 0.001
  odom_omega_bias_walk: 0.001
  imu_accel_noise: 0.05
  imu_gyro_noise: 0.005
  imu_attitude_noise: 0.005
  imu_accel_bias_walk: 0.002
  imu_gyro_bias_walk: 0.0005
