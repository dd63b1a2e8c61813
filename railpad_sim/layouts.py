"""Layouts of the Float64MultiArray messages railpad_sim publishes (ROS-free, for readers too).

Sample batch (``load_point/samples``): ``dim[0]`` label ``meta`` holding :data:`META_FIELDS`, then
``dim[1]`` label ``displacement_m``: the total load-point displacement (m) after steps
``first_step, first_step + 1, ...``. Sweep result (``sweep/results``): one point per message,
``dim[0]`` label ``result`` holding :data:`RESULT_FIELDS` (``settled`` as 1.0 / 0.0).
"""

META_FIELDS = ("first_step", "dt_s", "load_start_step", "static_load_N", "amplitude_N",
               "frequency_Hz")

RESULT_FIELDS = ("static_load_N", "frequency_Hz", "amplitude_N", "amplitude_m_per_N", "phase_deg",
                 "periods", "change", "settled")
