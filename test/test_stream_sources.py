"""Whose samples a sweep takes (railpad_sim.sweep.stream_sources), against a fake ROS graph."""
from railpad_sim.sweep.stream_sources import StreamSources, node_name, owner_name, publisher_id

TOPIC = "/t/load_point/samples"
OWNER = owner_name("/t")
TRACK, STRANGER, RESTARTED = b"\x01" * 16, b"\x02" * 16, b"\x03" * 16


class Graph:
    def __init__(self):
        self.publishers: list = []
        self.lookups = 0

    def __call__(self, topic):
        self.lookups += 1
        return list(self.publishers)


def sources():
    graph, logged = Graph(), []
    return graph, logged, StreamSources(graph, logged.append)


def test_names():
    assert owner_name("") == owner_name("/") == "/track_node"
    assert owner_name("/a/b/") == "/a/b/track_node" == node_name("/a/b", "track_node")
    assert publisher_id({"publisher_gid": {"data": TRACK}}) == TRACK
    assert publisher_id({"publisher_gid": {"data": list(TRACK)}}) == TRACK
    assert publisher_id({"publisher_gid": None}) is None and publisher_id(None) is None


def test_only_the_track_nodes_publisher_is_taken_and_looked_up_once():
    graph, logged, src = sources()
    graph.publishers = [(OWNER, TRACK), ("/t/forger", STRANGER)]
    assert src.accept(TOPIC, OWNER, TRACK)
    for _ in range(12):
        assert not src.accept(TOPIC, OWNER, STRANGER)
    assert all(src.accept(TOPIC, OWNER, TRACK) for _ in range(5))
    assert graph.lookups == 2          # once for each id not seen before
    assert src.ignored == {TOPIC: 12}
    assert logged == [f"{TOPIC}: {n} message(s) from node /t/forger, not {OWNER}, ignored and "
                      "not recorded" for n in (1, 10)]
    (line,) = src.report()
    assert line.startswith(f"{TOPIC}: 12 message(s) from other publishers")


def test_a_restarted_track_node_is_taken_once_the_graph_names_it():
    graph, logged, src = sources()
    graph.publishers = [(OWNER, TRACK)]
    assert src.accept(TOPIC, OWNER, TRACK)
    # the restarted node's first messages come before its name (discovery under way): not
    # taken, not judged for good, and not counted once it turns out to be the track_node
    graph.publishers = [("_NODE_NAMESPACE_UNKNOWN_/_NODE_NAME_UNKNOWN_", RESTARTED)]
    assert not any(src.accept(TOPIC, OWNER, RESTARTED) for _ in range(3))
    assert src.ignored == {TOPIC: 3} and not logged
    graph.publishers = [(OWNER, RESTARTED)]
    assert src.accept(TOPIC, OWNER, RESTARTED)
    assert src.ignored == {} and src.report() == []


def test_a_publisher_the_graph_never_names_is_ignored_and_reported():
    graph, logged, src = sources()
    graph.publishers = [(OWNER, TRACK), ("_NODE_NAMESPACE_UNKNOWN_/_NODE_NAME_UNKNOWN_",
                                         STRANGER)]
    assert not any(src.accept(TOPIC, OWNER, STRANGER) for _ in range(10))
    assert src.accept(TOPIC, OWNER, TRACK)
    assert logged == [f"{TOPIC}: 10 message(s) from a publisher the ROS graph does not name, "
                      f"not {OWNER}, ignored and not recorded"]
    assert src.ignored == {TOPIC: 10} and "10 message(s)" in src.report()[0]


def test_a_publisher_without_an_id_is_taken_and_a_second_owner_is_reported():
    graph, logged, src = sources()
    assert src.accept(TOPIC, OWNER, None) and graph.lookups == 0
    graph.publishers = [(OWNER, TRACK), (OWNER, STRANGER)]
    assert src.accept(TOPIC, OWNER, STRANGER) and src.impostors(TOPIC) == 1
    assert any("2 publishers of one track_node's name" in line for line in src.report())
