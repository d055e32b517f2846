# Parameters of the node `trajectory` (lwr_hybrid_control/trajectory_node.py), which plays the
# cyclic goal path of the paper, Sec. V-A (Fig. 4): S -> 1 -> 2 -> 3 -> 1 -> 2 -> 3 -> ...
# ROS 2 params-file format; floating point values are written with a decimal point so that ROS
# types them as doubles. Paper: Gonzales Marin & Weitschat, "Unified Impedance and Hybrid
# Force-Position Controller with Kinesthetic Filtering".
trajectory:
  ros__parameters:
    # Waypoints x y z [m] in frame_id, flat list; the first is the start S, the others form the
    # cycle. Table I: S = (-0.4, 0.0, 0.7), 1 = (-0.1, 0.2, 0.6), 2 = (-0.2, 0.0, 0.3),
    # 3 = (-0.2, -0.2, 0.5), robot base frame.
    waypoints: [-0.4, 0.0, 0.7, -0.1, 0.2, 0.6, -0.2, 0.0, 0.3, -0.2, -0.2, 0.5]
    # Duration of every segment, s (minimum-jerk timing: zero velocity at each waypoint).
    # The paper gives no timing; 2 s per segment.
    segment_duration: 2.0
    # Number of cycles 1 -> 2 -> 3 -> 1 after the approach S -> 1; 0 = forever. When done the
    # goal holds waypoint 1.
    cycles: 0
    # Publishing rate of goal_pose, Hz. On simulated time the timer can fire only when /clock
    # advances: at most 1 / clock_period of lwr_sim (100 Hz by default; clock_period 0 for more).
    rate: 100.0
    # Orientation quaternion x y z w (ROS order), constant along the path as in Sec. V-A
    # ("rotation components are left constant"); or 4 values per waypoint, slerped.
    # [1, 0, 0, 0] = 180 deg about the base x axis: the tool points down.
    orientation: [1.0, 0.0, 0.0, 0.0]
    # Frame of the published goal poses.
    frame_id: lwr_base_link
    # Time to hold S before moving, s.
    start_delay: 0.0
