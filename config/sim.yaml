# Parameters of the node `lwr_sim` (lwr_sim/sim_node.py) and the defaults of
# lwr_sim.physics.SimConfig (a test checks that both agree). ROS 2 params-file format; floating
# point values are written with a decimal point so that ROS types them as doubles.
# Plant: paper Sec. II-A, Eq. 1-3 (flexible-joint robot: link side, motor side, joint torque).
#
# ASSUMPTIONS: the paper and the LWR4 data sheet publish none of joint stiffness, rotor inertia,
# joint damping, motor friction, brake or contact properties. The values below are plausible
# orders of magnitude for a DLR/KUKA LWR4 with harmonic drives, not identified values.
lwr_sim:
  ros__parameters:
    # --- stepping (read at start-up) -------------------------------------------------------------
    # true: lock-step with the controller (deterministic, as fast as possible): state k is
    # published, one control period is simulated only when a motor_torques message arrives after
    # that, then state k+1 is published. No command timeout / brakes in lock-step (the sim waits).
    # false: real time, a timer paces the control periods to the wall clock.
    lockstep: false
    # Control period [s] (LWR4 FRI: 1 kHz).
    control_period: 0.001
    # Integration (docs/integration.md; read at start-up): 'implicitfast' = MuJoCo's semi-implicit
    # Euler with the velocity-dependent forces (joint damping D, motor friction, brake damping)
    # implicit, one model evaluation per sub-step; 'rk4' = the classical Runge-Kutta, four per
    # sub-step (the previous default: ~2.7x the cost per period in contact, for the same figures of
    # the experiments within 0.02 N / 0.15 mm).
    integrator: implicitfast
    # Sub-steps per control period. 4 -> h = 0.25 ms: the stiffest elastic mode (joint 7 with the
    # 0.3 kg tool, 802 Hz) has omega*h = 1.25: implicitfast (stable to omega*h ~ 2) puts it 1.3 %
    # high in frequency, 11 % low in damping (the 34 Hz mode of joints 1-2: -0.07 % and -0.2 %);
    # first order in h otherwise (test_physics.py: reference solution, full arm against a
    # converged run). Live stiffness changes are checked against the limit (joint 7 accepted up to
    # ~1.1e4 Nm/rad with the light tool at 4 sub-steps, ~2.4e4 at 6; sim_node.py).
    physics_substeps: 4
    # --- pacing (live) ---------------------------------------------------------------------------
    # Real-time mode: simulated time / wall time (1.0 = real time, 1 kHz).
    real_time_factor: 1.0
    # Real-time mode: no motor_torques for this long [s] (wall time) -> brakes engaged (as the real
    # LWR on a communication loss); released on the next valid command.
    command_timeout: 0.05
    # Lock-step: re-publish the current state every so often [s wall time] while waiting for a
    # command (kick-off, late or restarted controller). Read at start-up.
    republish_period: 0.1
    # Where a disturbance published in lwr_base_link acts (live): 'tcp' = on the tool about the TCP,
    # below the wrist F/T sensor (the sensor reads it together with the contact, a force loop
    # cannot see it); 'flange' = on the wrist about the flange, above the sensor: a push on the
    # robot as in Sec. V-C. Wrenches in lwr_tcp / lwr_ft_sensor always act on the tool.
    disturbance_point: tcp
    # /clock (live): simulated time between two messages [s], rounded to whole control periods;
    # 0 = every control period. The controller runs on the joint_states stamps and needs none;
    # the trajectory's 100 Hz timer needs 0.01 s. Each /clock message costs every node with
    # use_sim_time a callback: at 1 kHz, ~100-180 us of a 1 ms period with all nodes in one
    # process (benchmarks/bench_all.py).
    clock_period: 0.01
    # --- live views (read at start-up except ros_scene; docs/view.md) -------------------------------
    # Serve the 3D scene (arm, plate, force arrows, goal pose) and the plotted topics over Foxglove's
    # WebSocket protocol (foxglove-sdk); `bringup --foxglove` sets it. Off by default.
    foxglove: false
    # Address and TCP port of the server: localhost only by default (the scene is not for the
    # network); port 0 = any free one (the log line names it). 8765 is Foxglove's usual port.
    foxglove_host: 127.0.0.1
    foxglove_port: 8765
    # View updates per second of wall time [1, 100], for the Foxglove server and ros_scene alike
    # (one timer): each costs ~0.3 ms of the simulator's thread in slices of <= ~0.08 ms, 5 ms apart
    # (scene sampled, messages written, sent; benchmarks/bench_view.py), so 20/s is ~0.6 % of it;
    # a 3D view looks smooth at that rate. The recordings carry the scene at 100 Hz of simulated time (scene.RECORDING_RATE).
    view_rate: 20.0
    # Publish the same scene as ROS topics for RViz (live; docs/view.md, "RViz"): robot_description
    # (std_msgs/String, transient-local, once), /tf_static (transient-local) and /tf (tf2_msgs/
    # TFMessage; only where tf2_msgs is importable: it is not in the PyPI wheels, a full ROS 2
    # install has it; else skipped with a warning) and scene/markers (visualization_msgs/
    # MarkerArray), at view_rate in the view's own timer, never inside a control period. Off by
    # default. Measured on a quiet machine: in one process with the controller (bringup) no
    # deadline cost (+22 us of CPU per period); with the nodes as processes its synchronous DDS
    # write lost 1.5 % of the periods in two of three runs (docs/view.md, "What the views cost").
    ros_scene: false

    # --- joints, Eq. 3 (live: joint_stiffness, joint_damping) -------------------------------------
    # Joint stiffness K [Nm/rad] (ASSUMPTION; LWR-class harmonic drives with torque sensors are
    # ~1e4 Nm/rad). Lowest elastic modes ~33 Hz (joints 1-2), typical of the LWR.
    joint_stiffness: [15000.0, 15000.0, 10000.0, 10000.0, 10000.0, 5000.0, 5000.0]
    # Joint damping D [Nms/rad] (ASSUMPTION): about 8 % modal damping of the elastic modes.
    joint_damping: [12.0, 12.0, 5.0, 5.0, 3.0, 1.0, 0.2]
    # Reflected rotor inertia B [kg m^2] (motor side, link units; ASSUMPTION: motor rotor ~1e-5 kg
    # m^2 times gear ratio^2 ~ 160^2 at the big joints, smaller motors at the wrist). Read at start-up.
    rotor_inertia: [0.4, 0.4, 0.25, 0.25, 0.15, 0.06, 0.06]
    # Motor friction tau_f of Eq. 2 (ASSUMPTION, small): viscous [Nms/rad] and Coulomb [Nm],
    # on the rotor. Read at start-up.
    motor_viscous_friction: [0.5, 0.5, 0.3, 0.3, 0.2, 0.1, 0.1]
    motor_coulomb_friction: [0.5, 0.5, 0.3, 0.3, 0.2, 0.1, 0.1]
    # Brakes: stiff PD on the rotor position at engagement [Nm/rad], [Nms/rad] (damping ratio
    # ~0.7 with B), bounded by brake_torque_factor x the motor torque limits. Read at start-up.
    brake_stiffness: [500000.0, 500000.0, 300000.0, 300000.0, 300000.0, 150000.0, 150000.0]
    brake_damping: [630.0, 630.0, 380.0, 380.0, 300.0, 130.0, 130.0]
    brake_torque_factor: 1.5

    # --- tool and wrist F/T sensor (live) ----------------------------------------------------------
    # Mass [kg] of the tool below the sensor's measuring frame (URDF: 0.3 kg rod + ball tip; the
    # URDF inertia is scaled with it).
    tool_mass: 0.3
    # Sensor-driver tool-load compensation: subtract the weight of a tool of this mass [kg] with
    # centre of mass at this point [m, in lwr_ft_sensor] using the sensor's current orientation.
    # At rest the compensated reading is 0; contact forces then read directly (the controller's
    # tool_weight_compensation is off because of this).
    tool_compensation: true
    tool_compensation_mass: 0.3
    tool_compensation_com: [0.0, 0.0, 0.08]

    # --- contact plate (live: surface_enabled, surface_pose) ---------------------------------------
    surface_enabled: false
    # Pose of the contact face centre in lwr_base_link: x y z [m], roll pitch yaw [rad]; the face
    # normal (pointing out of the plate, towards the tool) is the +z axis of that frame.
    surface_pose: [-0.4, 0.0, 0.5, 0.0, 0.0, 0.0]
    # Plate size x y thickness [m] and Coulomb friction with the ball. Read at start-up.
    surface_size: [0.6, 0.6, 0.02]
    surface_friction: 0.2
    # MuJoCo contact softness (solref: time constant [s], damping ratio; solimp: dmin dmax width
    # midpoint power). A 12 N press penetrates < 1e-4 mm, no chatter at 0.25 ms. Read at start-up.
    contact_solref: [0.002, 1.0]
    contact_solimp: [0.95, 0.99, 0.001, 0.5, 2.0]

    # --- initial state (read at start-up) ----------------------------------------------------------
    # At rest, elastic static equilibrium theta0 = q0 + K^-1 g(q0) (holding torque tau_m = g(q0)).
    # Link configuration q0 [rad] ...
    initial_joint_positions: [0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0]
    # ... or, if not empty, q0 from an IK of this lwr_tcp pose in lwr_base_link (x y z roll pitch
    # yaw). The default joints above put the TCP at (-0.7269, 0.0, 0.4126) m, rpy (pi, -0.6416, pi).
    initial_tcp_pose: []

    # --- tool and hole fixture: the insertion task of Fig. 1 (docs/insertion.md) -------------------
    # Tool below the F/T sensor (read at start-up): 'ball' (the 15 mm ball tip of the paper's
    # experiments) or 'peg' (a square peg, box-shaped: MuJoCo's box-box collision gives the several
    # contact points a peg edge or face needs; its tip face is centred at the URDF's lwr_tcp, so the
    # controller's TCP is the peg tip). Both weigh tool_mass (URDF inertia).
    tool: ball
    # Peg: half its side [m] (a 20 mm square peg by default) and its length [m] from the tip face
    # up (at most the sensor-to-TCP distance, 0.135 m; a rod fills the rest). Read at start-up.
    peg_radius: 0.01
    peg_length: 0.06
    # Hole fixture (live: hole_enabled, hole_pose): pose of the centre of the hole's entry in
    # lwr_base_link, x y z [m] roll pitch yaw [rad]; its +z axis is the hole axis, out of the hole.
    hole_enabled: false
    hole_pose: [-0.55, 0.0, 0.3, 0.0, 0.0, 0.0]
    # Clearance per side [m] (hole half-width = peg_radius + hole_clearance), depth [m] down to the
    # floor, width of the 45 deg entry chamfer [m], Coulomb friction with the tool. Read at start-up.
    hole_clearance: 0.0005
    hole_depth: 0.03
    hole_chamfer: 0.005
    hole_friction: 0.0
    # --- sensing: what joint_states and ft_sensor/wrench report (lwr_sim/sensors.py,
    # docs/sensing.md; all read at start-up). ~/link_state and ~/tcp_pose stay the truth.
    # true: the exact truth, undelayed, theta_dot from the integrator (tests that need exact values).
    ideal_sensors: false
    # Seed of every noise source below (one numpy Generator): the same seed, bit-identical runs.
    sensor_seed: 1
    # Control periods between measuring and publishing (1: the controller's torque for period k
    # rests on the state of period k - 1, as on a 1 kHz fieldbus such as the LWR's FRI), lock-step
    # and real time alike. With it the force law's P path needs its low-pass (config/controller.yaml
    # force_p_filter_cutoff): without, the force-x wall contact of Sec. V-C became a 50 Hz limit
    # cycle with K_p = 0.5 (docs/sensing.md, "Delay").
    measurement_delay: 1
    # Wrist F/T sensor: an ATI Mini45, calibration SI-290-10 (ranges Fx, Fy +-290 N, Fz +-580 N,
    # Tx, Ty, Tz +-10 Nm), resolution 1/8 N (Fx, Fy, Fz) and 1/376 Nm (Tx, Ty, Tz).
    # SOURCE: ATI publishes them on https://www.ati-ia.com/Products/ft/ft_models.aspx?id=Mini45,
    # which could NOT be read here (no ATI datasheet among the searchable pages). The ranges and
    # the 1/8 N force resolution are corroborated by a public hardware plan citing that page
    # ("SI-290-10: +-290/580 N, 1/8 N"; docs/sensing.md, "The F/T figures' source"); the torque
    # resolution 1/376 Nm is quoted from memory and NOT confirmed. ATI's resolution is the
    # smallest change the sensor and its DAQ resolve, set by the noise: taken here as the count
    # size AND as one standard deviation of the white noise (an assumption, conservative: the
    # noise of the reading is sqrt(std^2 + q^2/12) = 0.135 N).
    ft_noise_std: [0.125, 0.125, 0.125, 0.0027, 0.0027, 0.0027]
    ft_resolution: [0.125, 0.125, 0.125, 0.0027, 0.0027, 0.0027]
    # Offset of the untared reading [N, Nm] (ASSUMPTION: an untared strain-gauge sensor reads a few
    # N and a few 10 mNm, about 1 % of the range; removed by the tare at start-up below).
    ft_bias: [1.5, -0.8, 2.5, 0.03, -0.02, 0.01]
    # Drift of the offset, a random walk [N/sqrt(s), Nm/sqrt(s)] (ASSUMPTION, typical of a silicon
    # strain-gauge sensor after warm-up at constant temperature: ~0.01 N over a 20 s experiment,
    # ~0.1 N, one count, over an hour; temperature changes drift more and call for a new tare).
    ft_bias_drift: [0.002, 0.002, 0.002, 4.0e-05, 4.0e-05, 4.0e-05]
    # The sensor electronics' low-pass [Hz], first order (ASSUMPTION: F/T DAQs offer selectable
    # low-pass filters; 150 Hz is an anti-aliasing setting well below the 500 Hz Nyquist frequency
    # of a reading at 1 kHz; phase lag 1 ms (1/(2 pi 150 Hz)) at low frequencies).
    ft_filter_cutoff: 150.0
    # Tare at start-up (the driver's bias command with the arm at rest and no contact): the reading
    # starts at zero, its offset is then only the drift. ~/tare_ft (std_srvs/Trigger) tares again.
    # The tare is the noise-free (averaged) reading, not rounded to counts: the noise dithers the
    # counts, so an average resolves below one (a whole-count tare left up to 0.06 N, which the
    # force law integrated into a drift along a free zero-force axis: docs/sensing.md).
    ft_tare_at_start: true
    # Motor position resolution [rad, link side] (ASSUMPTION: a 12-bit (4096 counts) encoder per
    # motor turn behind a ~160:1 harmonic drive, 2 pi / (4096 * 160) = 9.6e-6 rad; the LWR4's
    # resolution is not published). Differentiated at 1 kHz, one count is 9.6 mrad/s.
    encoder_resolution: [9.6e-06, 9.6e-06, 9.6e-06, 9.6e-06, 9.6e-06, 9.6e-06, 9.6e-06]
    # Joint torque sensor noise [Nm] (ASSUMPTION: 0.05 % of each joint's torque limit, 176 / 100 /
    # 38 Nm, typical of strain-gauge joint torque sensors; the controller does not use tau_J).
    joint_torque_noise_std: [0.09, 0.09, 0.05, 0.05, 0.05, 0.02, 0.02]
