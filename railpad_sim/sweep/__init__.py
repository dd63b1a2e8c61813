"""The receptance sweep without ROS: configuration (:mod:`.config`), points and their phases
(:mod:`.points`), the static-step wait (:mod:`.static_settle`), the track_nodes as the sweep
sees them (:mod:`.tracks`), the scheduler (:mod:`.scheduler`), the closing report
(:mod:`.report`) and the health status (:mod:`.status`). ``railpad_sim.ros.sweep_node`` wires
them to topics, services and the recording."""
