# The paper's Table 1: the quadrotor's physical parameters and thrust limit, written once.
# QuadrotorParams takes its defaults from this file, and every node that models the vehicle
# (quadrotor_sim, nmpc_controller) can load it with --params-file (installed as
# share/core_pkg/config/quadrotor_model.yaml). Units: SI.
/**:
  ros__parameters:
    mass: 0.8           # m [kg]
    gravity: 9.81       # g [m/s^2]
    jx: 0.0244          # J_x [kg m^2]
    jy: 0.0244          # J_y [kg m^2]
    jz: 0.0436          # J_z [kg m^2]
    arm_length: 0.162   # L, centre to rotor [m]
    gamma: 0.00217      # ratio of rotor angular momentum to lift [m]
    du_max: 1.96        # |F_i - m g / 4| bound per rotor [N]
