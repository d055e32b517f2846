# Parameters of the node `controller` (lwr_hybrid_control/controller_node.py) and the defaults of
# lwr_hybrid_control.hybrid_controller.ControllerConfig. ROS 2 params-file format; floating point
# values are written with a decimal point so that ROS types them as doubles.
# Paper: Gonzales Marin & Weitschat, "Unified Impedance and Hybrid Force-Position Controller with
# Kinesthetic Filtering" (the tables cited below are the paper's).
controller:
  ros__parameters:
    # --- task model (Sec. IV-A) ------------------------------------------------------------------
    # Selection vector s, order [x, y, z, rx, ry, rz] of the compliant frame; 1 = force/torque-
    # controlled axis, 0 = motion axis. Default: pure motion (no force-controlled axis).
    selection_vector: [0, 0, 0, 0, 0, 0]
    # General task model (docs/task_models.md, lwr_hybrid_control/task_model.py; Sec. III-A/B), an
    # alternative to selection_vector for motions no 0/1 vector expresses. task_twists: the k
    # consistent twists B (1 <= k <= 6), column after column, 6 values each [vx vy vz wx wy wz] in
    # Sigma_c, pseudo units of Eq. 16 (rotations times length_scale; at 1 m plain m and rad), e.g. a
    # screw of pitch h m/rad along z: [0, 0, h, 0, 0, 1]. task_wrenches: empty = the consistent
    # wrenches a are the reciprocal complement of B (B^T a = 0), or 6 (6 - k) values [fx fy fz mx my
    # mz] (moments divided by length_scale), checked for reciprocity. The PI force law acts in the
    # coordinates of a: each column belongs to one axis of Sigma_c and takes its force_kp, force_ki
    # and integral_limit. Refused: a length that is no multiple of 6, zero or dependent columns,
    # NaN/Inf, wrenches that are not reciprocal, wrenches without twists. Empty task_twists (the
    # default) = the task is selection_vector's; while task_twists is set, selection_vector is not
    # used. Switching between the two forms is a task change (a hand-over, docs/transitions.md);
    # twists equivalent to the selection vector move nothing. Not in the paper (its Sec. III
    # defines B and a, its Sec. IV-A builds them from s only).
    task_twists: []
    task_wrenches: []
    # Pose of the compliant frame Sigma_c: x y z [m], roll pitch yaw [rad] (REP-103 fixed axes), in
    # the frame compliant_frame_reference names (default: relative to the TCP where the task
    # starts, base axes; all zeros = Sigma_c at the task point with the base's axes, in which the
    # paper states its values, Sec. V-A). Goal, filtered and measured wrenches are taken about the
    # origin o_c: for torque-controlled axes o_c belongs at the contact/task point (Fig. 1), since a
    # moment about a distant o_c contains the lever arm (p_contact - o_c) x f of the contact force.
    compliant_frame: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    # What compliant_frame is given in (docs/transitions.md, "Task switches and where the compliant
    # frame sits"):
    #   task_start - the task-start frame: the base's axes, its origin at the task's reference point,
    #                the TCP where the task starts (the first control period and every task change).
    #                All zeros: Sigma_c at the task point, axes parallel to the base, as the paper's
    #                Fig. 1 places it; goals in base axes keep their meaning, and a rotation of the
    #                goal turns the tool about the TCP.
    #   base       - lwr_base_link: compliant_frame is the fixed pose of Sigma_c in the base frame. A
    #                rotation of the goal is then a rotation about an axis through o_c: at the TCP it
    #                carries a translation (o_c - p) x w, filtered along force axes with the rotation
    #                (o_c at the base origin: 0.1 rad about y moves the consistent goal 40 mm along z).
    # Not in the paper (its values are stated in the base frame, Sec. V-A).
    compliant_frame_reference: task_start
    # Length p of the pseudo-twists/pseudo-wrenches (Eq. 16), m: rotations are scaled by p and
    # moments by 1/p before filtering. 1 m = no rescaling.
    length_scale: 1.0
    # Metric of the filters (Eq. 13): 'identity' (Psi = psi = I6, the choice of Sec. III-A after
    # Eq. 15) or 'delta' (the reciprocal-product metric Delta of Sec. III-A).
    metric: identity
    # Which filter projects the goals (docs/insertion.md, "Invariance"): 'kinestatic' (Eq. 13/19,
    # the paper's, invariant under a rigid transformation of the compliant frame) or
    # 'selection_matrix' (the classical selection matrix carried to the reference point as
    # Eqs. 22-23; not invariant: with the compliant frame d away from the TCP a commanded rotation
    # about a force-controlled axis moves the TCP d per radian along a motion axis, Eq. 25). For
    # comparison only (the invariance experiment); not in the paper's controller.
    task_filter: kinestatic

    # --- Cartesian impedance (Sec. II-B, Eq. 5-6) -------------------------------------------------
    # Diagonal of the Cartesian stiffness K_x in the axes of the compliant frame (its rotation;
    # base axes for the default compliant_frame), at the TCP: 3 x N/m, 3 x Nm/rad, i.e.
    # K_x = blockdiag(R_c diag(k_t) R_c^T, R_c diag(k_r) R_c^T); damping_ratio per axis of it too.
    # Table II, free directions: 1500 N/m translational, 200 Nm/rad rotational. For the force
    # experiments Table II lowers the force axis to 500 N/m (x for the force along x, z for z).
    stiffness: [1500.0, 1500.0, 1500.0, 200.0, 200.0, 200.0]
    # Damping ratio zeta of D_x, designed from the Cartesian inertia Lambda by the factorization
    # D_x = A D_zeta K1 + K1 D_zeta A (Lambda = A A, K_x = K1 K1) of [17]. Table II: 0.7 (the table
    # lists it under "D_x [Ns/m]"; it is dimensionless).
    damping_ratio: 0.7
    # Time [s] over which a change of the impedance gains is interpolated linearly from the value
    # in force to the new one (0 = at once): stiffness, damping_ratio, the rotation of
    # compliant_frame (the stiffness is diagonal in its axes), nullspace_stiffness,
    # nullspace_damping, nullspace_posture, joint_limit_gain, joint_limit_margin and torque_limits.
    # A change during a ramp starts a new one from where the gains are. Along force-controlled
    # axes a stiffness change also moves the setpoint so that the spring keeps its share of the
    # press (K_new (x_d' - x) = K_old (x_d - x)): the contact force does not move. At once, a
    # stiffness change 500 -> 1500 N/m while pressing 10 N (Sec. V-C) stepped the torque by
    # 10.7 Nm in one period; 0.5 s spreads any such change over 500 periods (the torque steps of
    # that change: < 0.1 Nm per period). Not in the paper. Range [0, 10] s.
    impedance_ramp_time: 0.5
    # What the damper D_x of Eq. 5 acts on. The paper writes Eq. 5 for a fixed setpoint x_d, so it
    # damps the absolute velocity, -D_x J theta_dot. With a moving setpoint (the Table I path, up
    # to 0.35 m/s) that damper brakes the TCP against the motion: it lags the setpoint by about
    # D_x v / K_x, and since D_x (factorization design from Lambda) is not diagonal it also pushes
    # the TCP along axes the setpoint does not move on - along a filtered (force-controlled) axis
    # too. true: the damper acts on J theta_dot - xdot_d, xdot_d the twist of the rate-limited
    # setpoint (its change over the period; linear and angular). The setpoint is the filtered goal,
    # so xdot_d is zero along force-controlled axes by construction. For a setpoint at rest both
    # are the same. false: Eq. 5 exactly as printed. Switched on, the feed blends in linearly over
    # force_fade_time; switched off while the setpoint moves, the damping force changes by
    # D_x xdot_d at once. Not in the paper (its Eq. 5 assumes a fixed x_d).
    track_setpoint_velocity: true
    # Time constant [s] of a first-order low-pass on xdot_d before the damper (0 = none). The raw
    # xdot_d steps: a far goal starts the setpoint at max_linear_speed at once, a selection change
    # stops it along the new force axis at once, and goals arriving at 100 Hz (trajectory node) move
    # the rate-limited setpoint in bursts; unfiltered, the damper turns each into a force step of
    # D_x times the velocity step (tens of N). Low-passed, the force changes by at most that times
    # period / time constant per period; the cost is a lag of time constant x setpoint acceleration
    # (and some overshoot after a far goal: the feed outlasts the setpoint's stop by about this
    # time). At a task change (selection_vector, compliant_frame, length_scale, metric) the
    # setpoint turns at once; there the feed is blended linearly from the old to the new xdot_d
    # over force_fade_time. 10 ms: the 100 Hz goal bursts are smoothed (the torque ripple of the
    # Fig. 5 runs drops from ~45 to ~39 Nm peak) at little cost in tracking.
    setpoint_velocity_time_constant: 0.01
    # Inertia feed-forward of the setpoint's acceleration (lwr_hybrid_control/setpoint_feed.py;
    # not in the paper, an addition to Eq. 5): tau_ff = (M + B) Jbar xdd_d, Jbar = M^-1 J^T Lambda,
    # xdd_d the rate of the velocity feed above (bounded by max_linear/angular_acceleration), so
    # that the TCP accelerates with the setpoint instead of lagging until the spring makes the
    # force, and a pressed axis takes no inertial force from the arm's coupling (turning the tool
    # 0.1 rad at 0.5 rad/s, 4 rad/s^2 while pressing 10 N: 4.3-15.3 N without, 7.4-11.3 N with).
    # 'rotation': the angular part of xdd_d only; 'full': all of it (free-motion RMSE 5.0 -> 3.9 mm,
    # but in the transitions experiment it went unstable in phase C: not the default until
    # understood, docs/transitions.md); 'off': Eq. 5 alone. Needs track_setpoint_velocity. Not fed
    # forward: the release after a force -> motion hand-over (task_transition.ReleaseRamp).
    inertia_feedforward: rotation
    # Time constant [s] of a first-order low-pass on xdd_d before the feed-forward: the setpoint's
    # acceleration steps (the corners of its trapezoidal profile, a task change that blends the
    # velocity feed); unfiltered, the feed-forward turns each into a torque step of up to 4 Nm per
    # period (a 2 m/s^2 step at the press posture). 20 ms: at most ~0.4 Nm per period. Range [0, 1].
    inertia_feedforward_time_constant: 0.02
    # B of Eq. 2, the motors' reflected rotor inertia [kg m^2] per joint, used by the feed-forward
    # (below the joint resonance motor and link move together: the motor torques accelerate M + B).
    # The simulator's rotor_inertia (config/sim.yaml), not published LWR4 data. Range [0, 4].
    motor_inertia: [0.4, 0.4, 0.25, 0.25, 0.15, 0.06, 0.06]
    # Nullspace posture task of the redundant joint, projected with the dynamically consistent
    # nullspace (I - J^T Jbar^T): stiffness [Nm/rad], damping [Nms/rad] and posture [rad]. Not in
    # the paper (assumption). The posture is the one at the first control step while
    # nullspace_posture_at_start is true, else nullspace_posture (7 joint angles; its default is
    # the simulator's initial_joint_positions).
    nullspace_stiffness: 10.0
    nullspace_damping: 1.0
    nullspace_posture_at_start: true
    nullspace_posture: [0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0]
    # Joint-limit avoidance in the same nullspace task: a joint closer than joint_limit_margin [rad]
    # to a URDF limit is pushed back by joint_limit_gain [Nm/rad] x (margin - distance), zero at
    # the margin (no torque step on entering it), projected with the same dynamically consistent
    # projector, so it produces no Cartesian force. It can only use the redundancy (the elbow
    # swivel of the 7-DOF arm): a joint the Cartesian task itself drives to a limit is not held
    # off by it - the elbow J4 not at all (the swivel keeps the elbow angle: the projection of a J4
    # torque is zero). Margin 0.25 rad: the experiments' start postures (J6 0.27-0.28 rad from its
    # limit with ORIENTATION_MOTION/PRESS) start outside it. Not in the paper (assumption).
    joint_limit_margin: 0.25
    joint_limit_gain: 100.0

    # --- force control (Sec. II-C, Eq. 7-9; anti-windup Sec. IV-B) --------------------------------
    # w_fc = K_p (F_ext - F_d) + K_i integral(F_ext - F_d) dt per axis of Sigma_c, tau_fc = J^T w_fc.
    # The paper gives no gains (Table II lists only the impedance). Quasi-statically, against a
    # stiff surface the closed loop of the force error is first order with time constant
    # (1 + K_p) / K_i: 1.5 / 6 = 0.25 s, i.e. within 5 % in 0.75 s. K_p < 1 keeps the contact
    # loop gain moderate (the P path adds K_p times the contact stiffness to the spring).
    force_kp: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]        # dimensionless
    force_ki: [6.0, 6.0, 6.0, 6.0, 6.0, 6.0]        # 1/s
    # Corner [Hz] of a first-order low-pass on the P path only (w_fc = K_p LP(dF) + K_i int dF dt;
    # 0 = none, Eq. 9 as printed; lwr_hybrid_control/force.py). Not in the paper. Against a stiff
    # contact the P path closes a loop through the arm's contact mode (the tool pinned, the elastic
    # joints ringing: 37 Hz at rest on the force-x wall, 45-55 Hz while sliding along it), lightly
    # damped (D_x is designed for K_x = 500 N/m, not for the contact). Its loop gain there is K_p
    # times that resonance, and the measurement lags it (the F/T sensor's 150 Hz filter 18 deg, the
    # 100 Hz wrench filter 27 deg, one period of fieldbus delay 18 deg at 50 Hz). Measured stability
    # limits of force-x without this filter: K_p < 0.7 undelayed, K_p < 0.5 with the fieldbus's one
    # period of delay (config/sim.yaml measurement_delay): the experiments' K_p = 0.5 ran into a
    # 50 Hz limit cycle bouncing on the wall. A lower K_p instead costs the push rejection (peak
    # ~10 N + 8 N / (1 + K_p): 16.9 N at K_p 0.4, 17.6 N at 0.2 with K_i kept at (1 + K_p) / 0.25 s,
    # band 13-17 N). 20 Hz cuts the P path's gain at 50 Hz to 0.37 and leaves it where the force loop
    # works (0.64 Hz: 1.8 deg) and where a push is answered (force-x push peak 16.1 N, as undelayed);
    # with it force-x holds with K_p up to 1.0 with delay 1 (docs/sensing.md, "Delay").
    force_p_filter_cutoff: 20.0
    # val_max of the anti-windup rule (Sec. IV-B), N (forces) and Nm (moments). After a contact
    # loss the output stays at about val_max, so the tool travels val_max / K_axis through the
    # impedance spring: 100 N / 500 N/m (Table II, force axis) = 0.2 m, the ~20 cm of Sec. V-C.
    # 10 Nm / 200 Nm/rad (Table II, rotations) = 0.05 rad for the torque axes.
    integral_limit: [100.0, 100.0, 100.0, 10.0, 10.0, 10.0]
    # Enable the anti-windup rule. Without it the integral is unbounded (Fig. 6a): only the torque
    # limits bound the motion after a contact loss.
    anti_windup: true
    # Time constant [s] with which the integral of an axis that leaves the force-controlled
    # subspace fades to zero (bumpless selection-vector changes); also the time over which the
    # damper's setpoint-velocity feed is blended at a task change (track_setpoint_velocity).
    # Not in the paper.
    force_fade_time: 0.2

    # --- command conditioning ---------------------------------------------------------------------
    # Rate limits of the impedance setpoint x_d towards the filtered goal pose: m/s and rad/s
    # (the linear one lowered while the TCP lags: limit_tcp_speed below).
    max_linear_speed: 0.6  # above the Table I path's peak speed (0.35 m/s at 2 s per segment)
    max_angular_speed: 0.5
    # Acceleration limits of x_d towards a goal that is not streamed (a single goal, a jump; see
    # goal_stream_max_interval), m/s^2 and rad/s^2: the speed ramps up and down (trapezoidal
    # profile, stopping at the goal) instead of stepping to the speed limits, which the TCP then
    # overshot by 22 % (0.735 m/s for a 0.45 m move). Streamed goals are smooth by themselves:
    # only the speed limits apply. The Table I path accelerates at <= 0.55 m/s^2. Not in the paper.
    max_linear_acceleration: 2.0
    max_angular_acceleration: 4.0
    # The TCP's speed too (not in the paper): the TCP lags an accelerating x_d by the inertia's share
    # of the spring and, closing that lag when the acceleration ends, runs faster than x_d. The lag
    # is predicted from x_d's own motion (the impedance along its way, lambda e'' + d e' + k e =
    # lambda xdd_d + d (xdot_d - its low-passed feed); nothing measured, so a TCP held off x_d by a
    # contact or a joint limit is not slowed for) and x_d's linear speed limit is lowered by
    # min(sqrt(k/lambda), k/d) times it (lwr_hybrid_control/setpoint_limits.py). A goal behind the
    # base, (0.8, 0, 0.5) from S, folds the elbow while x_d accelerates: the TCP lagged 22 mm and then
    # ran at 0.73 m/s (1.22 x max_linear_speed); with this 0.66 m/s. false: x_d's own limits only.
    limit_tcp_speed: true
    # The setpoint's leash (lwr_hybrid_control/setpoint_limits.py; not in the paper): along the
    # motion-controlled axes of Sigma_c the setpoint x_d leads the TCP by at most setpoint_leash [m]
    # and setpoint_leash_angle [rad]; the spring's pull saturates at K_x times these. A goal the arm
    # cannot reach then stops the TCP at the end of the workspace with x_d held at the leash
    # (unleashed, (-1.0, 0.5, 0.5) from S flung the TCP at 4.2 m/s through the straight-elbow
    # singularity); held for 0.5 s, the node warns that the goal is out of reach. The setpoint
    # leads the TCP by < 1 cm along the Table I path: slack there.
    setpoint_leash: 0.05
    setpoint_leash_angle: 0.2
    # The setpoint's workspace (lwr_hybrid_control/workspace.py; not in the paper): the goal the
    # setpoint moves to, and the setpoint itself, keep the wrist point (axes of J5-J7) so close to
    # the shoulder (J1-J3) that the elbow J4 stays bent by at least min_elbow_angle [rad]. A goal
    # beyond is replaced by the nearest pose within, at its orientation (along the motion axes of
    # Sigma_c), where the setpoint brakes and stops; the node warns that the goal is out of reach.
    # Pulled onto the straight elbow (the workspace's end) by the leashed spring, the arm flipped
    # its elbow through that singularity and went unstable ((-1.0, 0.5, 0.5) from S with the press
    # orientation: 12 m/s at the TCP). 0.5 rad keeps the wrist point 2.5 cm inside the straight
    # elbow's reach (0.765 of 0.79 m from the shoulder); the TCP overshoots the stopped setpoint by
    # ~1 cm there, |J4| stays >= 0.24 rad. 0 = the straight elbow itself. Range [0, 1.5] rad.
    min_elbow_angle: 0.5
    # Streamed goals (lwr_hybrid_control/goal_stream.py; not in the paper): goal poses arriving
    # no more than goal_stream_max_interval [s] apart are a stream; their consistent goals are
    # interpolated into a target smooth at the control rate (C1: a cubic Hermite per goal, the
    # quadratic B-spline of evenly spaced goals, 1.5 intervals behind them), with its velocity
    # estimated from the stream; the setpoint follows the target within the rate limits above.
    # A goal after a longer pause, or one whose step from the last goal is faster than the rate
    # limits (a jump), is a target at once (rate-limited as before). 0.15 s: streams of 10 Hz and
    # faster, with 50 % jitter. 0: no interpolation (every goal a target at once).
    goal_stream_max_interval: 0.15
    # Bounded approach (lwr_hybrid_control/approach.py, like the speed limits of UR's force mode;
    # not in the paper): along a force-controlled translational axis with a force goal, until the
    # measured force along it first reaches approach_contact_force (or half the goal, if smaller),
    # the force error the PI law sees is scaled by clip(1 - v / max_approach_speed, -1, 1), v the
    # TCP speed in the direction the law pushes: the approach is driven, but at no more than
    # max_approach_speed [m/s] and without a wound-up integral at the touch. A new goal wrench or
    # selection_vector starts a new approach; a contact loss does not (Sec. V-C's travel: val_max /
    # K_x, the anti-windup's bound). 0.02 m/s: the first touch peaks at <= 1.5 x goals of 5-20 N on
    # the 10 ms average (the Sec. V-C set-ups: 78 N raw / 31 N for 10 N unbounded, at 0.12 m/s); the
    # 4 cm to the plate then take ~1.6 s. 0 = no bound (the force law as printed).
    max_approach_speed: 0.02
    # Also the push back along the setpoint's lead above which the leash (below) takes a stalled
    # TCP for a press on a surface, not for a goal out of reach.
    approach_contact_force: 1.0
    # Rate limit of the desired wrench F_d towards the filtered goal wrench: N/s for the force,
    # Nm/s for the moment (one value for both).
    max_wrench_rate: 50.0
    # F/T data older than this [s] freezes the force loop (integral held, P term zero).
    ft_timeout: 0.05
    # Subtract the tool's weight (mass and centre of mass of the URDF links below lwr_ft_sensor)
    # from the F/T reading. Off: the simulator's sensor driver already removes the tool load
    # (config/sim.yaml tool_compensation); turn on for an uncompensated sensor.
    tool_weight_compensation: false
    # Where the force law's output wrench w_fc (Sigma_c axes) acts, tau_fc = J^T w (Eq. 9):
    #   tcp              - at the TCP (Eq. 9 as printed: the bracket multiplies the TCP Jacobian
    #                      directly): a force-controlled force is a pure force at the tool, a
    #                      torque-controlled moment a pure couple; no moment from a lever arm.
    #   compliant_origin - about o_c, moved to the TCP (m_tcp = m + (o_c - p_tcp) x f): the screw
    #                      of the kinestatic task model; equals 'tcp' when o_c is at the TCP.
    # The wrench error itself is always formed in Sigma_c about o_c (the frame of the filtered
    # goal w_a).
    force_application_point: tcp

    # --- measurement filtering (lwr_hybrid_control/measurement_filter.py, docs/sensing.md) ---------
    # First-order low-pass corners [Hz] (0 = none) of the measured wrench (before the force law,
    # Eq. 7-9; ~/measured_wrench shows it filtered) and of the joint velocity theta_dot (before the
    # damper of Eq. 5 and the nullspace damping). The robot's velocities are differentiated encoder
    # positions (Sec. II-B; one count per period is ~10 mrad/s) and its F/T reading is noisy
    # (config/sim.yaml). Pressing 10 N at rest (force-z set-up) the largest torque std over the
    # joints is 0.039 Nm with both at 100 Hz (0.049 without the velocity filter, 0.046 without the
    # wrench filter, 0.056 without both), 0.013 Nm with ideal sensors.
    # Phase cost -atan(f / f_c), a delay of 1/(2 pi f_c) = 1.6 ms: at the force loop's bandwidth
    # K_i / (1 + K_p) = 4 rad/s (0.64 Hz) 0.37 deg, at the impedance's natural frequency (~3 Hz
    # along z, 1500 N/m, ~5 kg) 1.7 deg. A 30 Hz wrench filter smoothed a little more (0.034 Nm)
    # but showed a contact loss late (3.1 N of the 10 N still read 10 ms after it).
    wrench_filter_cutoff: 100.0
    velocity_filter_cutoff: 100.0

    # --- robot ------------------------------------------------------------------------------------
    # Motor torque limits [Nm] the output is clipped to: the LWR4 limits of the URDF
    # (176, 176, 100, 100, 100, 38, 38); lower values are allowed, higher ones refused.
    torque_limits: [176.0, 176.0, 100.0, 100.0, 100.0, 38.0, 38.0]
    # Largest change of any motor torque from one control period to the next [Nm per period]
    # (delta_tau_max of Mayr's and Franka's impedance controllers): the commanded torque moves at
    # most this far toward the law's value each period, before the torque limits. The ramps above
    # keep gain changes far below it (< 0.02 Nm per period measured); this bounds what no ramp
    # covers (joint_stiffness, track_setpoint_velocity switched off while moving, a task switch, a
    # goal that jumps), so that no parameter change of any kind steps the torque by more. It also
    # clips what is no parameter change. Measured in the short experiments (no bound -> 2 Nm): the
    # 100 Hz goals step the torque by up to 2.6 Nm in free motion and in the filter experiments
    # (filter-z deviation 1.7 -> 1.8 mm), the first contact of force-z by up to 16 Nm (peak impact
    # on the 10 ms average 30.9 -> 33.9 N); every band of Sec. V holds. 1 Nm (Franka's value) moved
    # filter-z's deviation to 2.2 mm, out of its 2 mm band, as long as the 100 Hz goals arrive in
    # bursts. 0 = no bound. Not in the paper. Range [0, 176] Nm.
    max_torque_step: 2.0
    # Joint stiffness K [Nm/rad] the controller assumes for the auxiliary link position
    # q_bar = theta - K^-1 g(q_bar) (Sec. II-B, [17]). Must match the plant: these are the values of
    # the simulator (config/sim.yaml joint_stiffness), not published LWR4 data.
    joint_stiffness: [15000.0, 15000.0, 10000.0, 10000.0, 10000.0, 5000.0, 5000.0]
