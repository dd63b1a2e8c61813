"""The load-command inbox (ROS-free): counts, the last-accepted-wins superseding, floods."""
from railpad_sim.sweep import commands as cm


def test_a_steady_stream_is_no_flood_and_a_burst_is_one():
    box = cm.CommandInbox()
    for k in range(50):                         # 50 commands over 5 s: a sweep's pace
        box.put(k, 0.1 * k)
    assert box.floods == 0 and not box.flooding(5.0) and box.flood_report(5.0) == ""
    assert box.take() == list(range(50)) and box.take() == [] and not box
    for k in range(cm.FLOOD_COMMANDS + 1):       # 101 within 0.1 s
        box.put(k, 10.0 + k * 1e-3)
    assert box.floods == 1 and box.flooding(10.2) and not box.flooding(12.0)
    line = box.flood_report(10.2)
    assert "load_command flood: 151 command(s) received" in line
    assert box.flood_report(11.0) == ""          # at most every FLOOD_REPORT_EVERY_S


def test_a_reported_loss_is_a_flood_and_counted():
    box = cm.CommandInbox()
    box.put("a", 0.0)
    box.lost(95, 0.5)
    box.superseded(3)
    c = box.counts(0.6)
    assert c == {"commands_received": 1, "commands_superseded": 3, "commands_lost": 95,
                 "command_floods": 1, "command_flood_now": True}
    assert "95 lost by the middleware" in box.flood_report(0.6)
