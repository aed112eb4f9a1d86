"""glider_msgs_py.bag without DDS: schemas, writing, reading back with the mcap tools, chunk
flushing and reading a file cut short by a kill."""
import math
import shutil

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from glider_msgs_py import bag
from glider_msgs_py.bag import BagWriter, bag_topics, decode_bag, definitions, message_definition, read_bag

rclpy_serialization = pytest.importorskip("rclpy.serialization")
serialize_message = rclpy_serialization.serialize_message
deserialize_message = rclpy_serialization.deserialize_message

from geometry_msgs.msg import Quaternion  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

SEP = "=" * 80
S = 1_000_000_000


def _imu(k):
    m = Imu()
    m.header.stamp.sec, m.header.stamp.nanosec = k // 10, (k % 10) * 100_000_000
    m.header.frame_id = "base_link"
    m.orientation = Quaternion(x=0.0, y=0.0, z=math.sin(k / 20), w=math.cos(k / 20))
    m.angular_velocity.z = 0.01 * k
    m.linear_acceleration.z = -9.81
    m.orientation_covariance[0] = 1e-4 * (k + 1)
    return m


def _odom(k):
    m = Odometry()
    m.header.stamp.sec = k // 10
    m.header.frame_id = "odom"
    m.child_frame_id = "base_link"
    m.pose.pose.position.x = 0.5 * k
    m.pose.pose.position.z = -0.2 * k
    m.twist.twist.linear.x = 0.3
    m.pose.covariance[35] = float(k)
    return m


def _write_sample(bag_dir, seconds=10, hz=10, chunk_period_s=1.0):
    """Imu, Float64 and Odometry at `hz` for `seconds` of log time. Returns the sent messages."""
    sent = []
    w = BagWriter(bag_dir, chunk_period_s=chunk_period_s)
    w.add_topic("/glider/imu", "sensor_msgs/msg/Imu")
    w.add_topic("/glider/depth", "std_msgs/msg/Float64")
    w.add_topic("/glider/odom", "nav_msgs/msg/Odometry")
    for k in range(seconds * hz):
        t = 1_000 * S + k * (S // hz)
        for topic, msg in (("/glider/imu", _imu(k)), ("/glider/depth", Float64(data=0.25 * k)),
                           ("/glider/odom", _odom(k))):
            w.write(topic, serialize_message(msg), t)
            sent.append((topic, t, msg))
    w.close()
    return w, sent


# ------------------------------------------------------------------------------ schema text


def test_imu_definition_lists_each_dependency_once():
    text = message_definition("sensor_msgs/msg/Imu")
    assert text.startswith(open(definitions.interface_file("sensor_msgs", "Imu", "msg")).read())
    for dep in ("std_msgs/Header", "geometry_msgs/Quaternion", "builtin_interfaces/Time",
                "geometry_msgs/Vector3"):
        assert text.count(f"MSG: {dep}\n") == 1, dep
        assert f"{SEP}\nMSG: {dep}\n" in text
    assert text.count(SEP) == 4
    assert "MSG: sensor_msgs/Imu" not in text      # the root has no separator


def test_definition_field_parsing():
    deps = definitions.field_dependencies(
        "Header header\n"
        "string<=8 name  # bounded string\n"
        "int32 FOO=3\n"
        "string BAR=\"x # not a comment\"\n"
        "Point[] points\n"
        "geometry_msgs/Vector3[3] fixed\n"
        "geometry_msgs/msg/Twist[<=4] bounded\n"
        "builtin_interfaces/Time stamp\n"
        "  # comment line\n"
        "uint8[] data\n", "pkg")
    assert deps == ["builtin_interfaces/Time", "geometry_msgs/Twist", "geometry_msgs/Vector3",
                    "pkg/Point", "std_msgs/Header"]


@pytest.mark.parametrize("type_name", ["sensor_msgs/msg/Imu", "nav_msgs/msg/Odometry",
                                       "std_msgs/msg/Float64", "rosgraph_msgs/msg/Clock",
                                       "diagnostic_msgs/msg/DiagnosticArray",
                                       "sensor_msgs/msg/NavSatFix", "sensor_msgs/msg/JointState"])
def test_definitions_parse_with_mcap_ros2(type_name):
    from mcap_ros2._dynamic import generate_dynamic
    assert type_name in generate_dynamic(type_name, message_definition(type_name))


def test_unknown_type_raises():
    with pytest.raises(LookupError):
        message_definition("no_such_msgs/msg/Nothing")


# ------------------------------------------------------------------------------ write, read back


def test_written_bag_decodes_with_mcap_tools(tmp_path):
    bag_dir = tmp_path / "run1"
    w, sent = _write_sample(bag_dir, seconds=3)
    mcap_path = bag_dir / "run1_0.mcap"
    assert w.path == mcap_path and mcap_path.is_file()

    with open(mcap_path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        assert header.profile == "ros2"
        summary = reader.get_summary()
        schemas = {s.id: s for s in summary.schemas.values()}
        assert {s.encoding for s in schemas.values()} == {"ros2msg"}
        assert {s.name for s in schemas.values()} == {
            "sensor_msgs/msg/Imu", "std_msgs/msg/Float64", "nav_msgs/msg/Odometry"}
        for ch in summary.channels.values():
            assert ch.message_encoding == "cdr"
            assert "offered_qos_profiles" in ch.metadata
        got = [(ch.topic, msg.log_time, ros) for _s, ch, msg, ros in reader.iter_decoded_messages()]
    assert len(got) == len(sent)
    for (topic, t, orig), (g_topic, g_t, dec) in zip(sent, got):
        assert (g_topic, g_t) == (topic, t)
        if topic == "/glider/depth":
            assert dec.data == orig.data
        elif topic == "/glider/imu":
            assert dec.header.frame_id == "base_link"
            assert dec.header.stamp.sec == orig.header.stamp.sec
            assert dec.header.stamp.nanosec == orig.header.stamp.nanosec
            assert dec.orientation.z == orig.orientation.z and dec.orientation.w == orig.orientation.w
            assert dec.angular_velocity.z == orig.angular_velocity.z
            assert list(dec.orientation_covariance) == list(orig.orientation_covariance)
        else:
            assert dec.child_frame_id == "base_link"
            assert dec.pose.pose.position.x == orig.pose.pose.position.x
            assert dec.pose.pose.position.z == orig.pose.pose.position.z
            assert list(dec.pose.covariance) == list(orig.pose.covariance)

    # our own readers agree
    raw = read_bag(bag_dir)
    assert [(m[0], m[2]) for m in raw] == [(s[0], s[1]) for s in sent]
    decoded = decode_bag(mcap_path)
    assert [d[3] for d in decoded] == [s[2] for s in sent]       # generated msgs compare by value
    assert bag_topics(bag_dir) == {"/glider/imu": "sensor_msgs/msg/Imu",
                                   "/glider/depth": "std_msgs/msg/Float64",
                                   "/glider/odom": "nav_msgs/msg/Odometry"}


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_indexes_statistics_and_crcs_are_valid(tmp_path, compression):
    """The chunk and message indexes, statistics and CRCs that BagWriter packs itself, as the
    mcap readers use them: filtered, reversed and time-bounded reads, and a CRC-checking scan."""
    from mcap.reader import NonSeekingReader
    bag_dir = tmp_path / compression
    w = BagWriter(bag_dir, compression=compression)
    w.add_topic("/glider/depth", "std_msgs/msg/Float64")
    w.add_topic("/glider/imu", "sensor_msgs/msg/Imu")
    sent = []
    for k in range(50):                              # 5 s at 10 Hz: 5 chunks
        t = 7 * S + k * (S // 10)
        for topic, msg in (("/glider/depth", Float64(data=float(k))), ("/glider/imu", _imu(k))):
            w.write(topic, serialize_message(msg), t)
            sent.append((topic, t))
        if k == 20:                                  # a topic that appears mid-recording
            w.add_topic("/glider/odom", "nav_msgs/msg/Odometry")
        if k > 20:
            w.write("/glider/odom", serialize_message(_odom(k)), t)
            sent.append(("/glider/odom", t))
    w.close()
    with open(w.path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        stats = summary.statistics
        assert stats.message_count == len(sent) and stats.chunk_count == len(summary.chunk_indexes) == 5
        assert (stats.message_start_time, stats.message_end_time) == (7 * S, 7 * S + 49 * (S // 10))
        ids = {ch.topic: ch.id for ch in summary.channels.values()}
        assert dict(stats.channel_message_counts) == {ids["/glider/depth"]: 50, ids["/glider/imu"]: 50,
                                                      ids["/glider/odom"]: 29}
        expected = "" if compression == "none" else compression
        assert {c.compression for c in summary.chunk_indexes} == {expected}
        for topic in ids:
            got = [m.log_time for _s, _c, m in reader.iter_messages(topics=[topic])]
            assert got == [t for tp, t in sent if tp == topic]
        assert len(list(reader.iter_messages(reverse=True))) == len(sent)
        window = [m.log_time for _s, _c, m in reader.iter_messages(starting_at=9 * S, ending_before=10 * S)]
        assert window and min(window) >= 9 * S and max(window) < 10 * S
    with open(w.path, "rb") as f:
        reader = NonSeekingReader(f, validate_crcs=True)
        scanned = [(c.topic, m.log_time) for _s, c, m in reader.iter_messages()]
    assert scanned == sent


def test_metadata_yaml(tmp_path):
    bag_dir = tmp_path / "meta"
    w, sent = _write_sample(bag_dir, seconds=2)
    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9
    assert info["storage_identifier"] == "mcap"
    assert info["ros_distro"] == "jazzy"
    assert info["message_count"] == len(sent) == 60
    assert info["starting_time"]["nanoseconds_since_epoch"] == 1_000 * S
    assert info["duration"]["nanoseconds"] == 19 * (S // 10)
    assert info["relative_file_paths"] == ["meta_0.mcap"]
    assert info["files"] == [{"path": "meta_0.mcap",
                              "starting_time": {"nanoseconds_since_epoch": 1_000 * S},
                              "duration": {"nanoseconds": 19 * (S // 10)}, "message_count": 60}]
    assert info["compression_format"] == "" and info["compression_mode"] == ""
    assert info["custom_data"] == {}
    topics = {e["topic_metadata"]["name"]: e for e in info["topics_with_message_count"]}
    assert set(topics) == {"/glider/imu", "/glider/depth", "/glider/odom"}
    for e in topics.values():
        assert e["message_count"] == 20
        md = e["topic_metadata"]
        assert md["serialization_format"] == "cdr"
        assert md["offered_qos_profiles"] == []
        assert md["type_description_hash"].startswith("RIHS01_")
    assert topics["/glider/depth"]["topic_metadata"]["type"] == "std_msgs/msg/Float64"


def test_provisional_metadata_and_idempotent_close(tmp_path):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    bag_dir = tmp_path / "prov"
    w = BagWriter(bag_dir)
    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == 0 and info["files"][0]["path"] == "prov_0.mcap"
    assert info["custom_data"]
    w.add_topic("/d", "std_msgs/Float64",
                offered_qos_profiles=[QoSProfile(depth=7, reliability=ReliabilityPolicy.RELIABLE)])
    w.add_topic("/d", "std_msgs/msg/Float64")                    # same type again: no-op
    with pytest.raises(ValueError):
        w.add_topic("/d", "std_msgs/msg/String")
    with pytest.raises(KeyError):
        w.write("/nope", b"", 0)
    w.write("/d", serialize_message(Float64(data=1.0)), 5)
    w.close()
    w.close()
    with pytest.raises(ValueError):
        w.write("/d", b"", 6)
    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == 1 and info["custom_data"] == {}
    qos = info["topics_with_message_count"][0]["topic_metadata"]["offered_qos_profiles"]
    assert qos[0]["depth"] == 7 and qos[0]["reliability"] == "reliable"
    assert qos[0]["history"] == "keep_last" and qos[0]["durability"] == "volatile"
    from glider_sim.ros.lockstep import volatile_writers
    assert volatile_writers(bag_dir) == {"/d": ["volatile"]}      # a late-matched reader lacks its first
    with open(bag_dir / "prov_0.mcap", "rb") as f:
        ch = next(iter(make_reader(f).get_summary().channels.values()))
    assert yaml.safe_load(ch.metadata["offered_qos_profiles"])[0]["depth"] == 7
    with pytest.raises(FileExistsError):
        BagWriter(bag_dir)


# ------------------------------------------------------------------------------ chunking


def test_chunk_period_is_honoured(tmp_path):
    bag_dir = tmp_path / "chunks"
    w = BagWriter(bag_dir, chunk_period_s=1.0)
    w.add_topic("/glider/depth", "std_msgs/msg/Float64")
    times = [k * (S // 10) for k in range(100)]                    # 10 s at 10 Hz
    for i, t in enumerate(times):
        w.write("/glider/depth", serialize_message(Float64(data=float(i))), t)
        # whatever is on disk now: every message older than one chunk period is there
        on_disk = [m[2] for m in read_bag(w.path)]
        assert on_disk == [x for x in times[:len(on_disk)]]
        assert all(x in on_disk for x in times[:i + 1] if x <= t - S)
    w.close()
    with open(w.path, "rb") as f:
        summary = make_reader(f).get_summary()
    chunks = summary.chunk_indexes
    assert len(chunks) == 10 == summary.statistics.chunk_count
    for c in chunks:
        assert c.message_end_time - c.message_start_time < S
    assert sum(summary.statistics.channel_message_counts.values()) == 100


def test_size_limit_also_closes_chunks(tmp_path):
    w = BagWriter(tmp_path / "big", chunk_period_s=100.0, chunk_size=2000)
    w.add_topic("/glider/odom", "nav_msgs/msg/Odometry")
    for k in range(40):
        w.write("/glider/odom", serialize_message(_odom(k)), k)
    w.close()
    with open(w.path, "rb") as f:
        assert len(make_reader(f).get_summary().chunk_indexes) >= 10


# ------------------------------------------------------------------------------ truncation


@pytest.mark.parametrize("cut", [0.3, 0.5])
def test_truncated_file_reads_up_to_the_damage(tmp_path, cut):
    """Cut off the last `cut` of the bytes (0.3 loses the summary; 0.5 also cuts into the data)."""
    bag_dir = tmp_path / "trunc"
    w, sent = _write_sample(bag_dir, seconds=10)
    full = read_bag(bag_dir)
    assert len(full) == len(sent)
    cut_path = tmp_path / "cut.mcap"
    shutil.copy(w.path, cut_path)
    size = cut_path.stat().st_size
    with open(cut_path, "r+b") as f:
        f.truncate(int(size * (1 - cut)))
    with pytest.raises(bag.BagDamaged):
        read_bag(cut_path, strict=True)
    got = read_bag(cut_path)
    assert len(got) >= (0.6 if cut == 0.3 else 0.3) * len(sent)
    assert got == full[:len(got)]                                   # a clean prefix, in order
    assert len(got) % 30 == 0                                       # whole 1 s chunks only
    classes = {"sensor_msgs/msg/Imu": Imu, "std_msgs/msg/Float64": Float64,
               "nav_msgs/msg/Odometry": Odometry}
    for (topic, type_name, t, data), (s_topic, s_t, s_msg) in zip(got, sent):
        assert (topic, t) == (s_topic, s_t)
        assert deserialize_message(data, classes[type_name]) == s_msg
    assert len(decode_bag(cut_path)) == len(got)


def test_truncated_inside_a_chunk_returns_all_complete_chunks(tmp_path):
    w, sent = _write_sample(tmp_path / "mid", seconds=10)
    full = read_bag(w.path)
    with open(w.path, "rb") as f:
        chunks = sorted(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    data = w.path.read_bytes()
    p = tmp_path / "cut.mcap"
    for i in (0, 3, 9):
        c = chunks[i]
        for end, expect in ((c.chunk_start_offset + 5, i), (c.chunk_start_offset + c.chunk_length // 2, i),
                            (c.chunk_start_offset + c.chunk_length - 1, i),
                            (c.chunk_start_offset + c.chunk_length, i + 1),      # indexes missing
                            (c.chunk_start_offset + c.chunk_length + 3, i + 1)):
            p.write_bytes(data[:end])
            got = read_bag(p)
            assert got == full[:30 * expect], (i, end)


def test_file_cut_inside_header_or_empty(tmp_path):
    w, _ = _write_sample(tmp_path / "tiny", seconds=1)
    p = tmp_path / "head.mcap"
    p.write_bytes(w.path.read_bytes()[:20])
    assert read_bag(p) == []
    with pytest.raises(FileNotFoundError):
        read_bag(tmp_path / "missing")


# ------------------------------------------------------------------------------ repair


def _rosbags_read(bag_dir):
    """(topic, log time, message) of every message, read by rosbags' AnyReader (third party)."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    with AnyReader([bag_dir], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        return [(c.topic, t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()]


def test_repair_keeps_every_complete_chunk_and_third_party_readers_open_it(tmp_path):
    """A recording cut inside its 7th chunk (as a SIGKILL leaves it: no summary, no end magic)."""
    bag_dir = tmp_path / "killed"
    w, sent = _write_sample(bag_dir, seconds=10)
    meta_before = (bag_dir / "metadata.yaml").read_text()
    with open(w.path, "rb") as f:
        chunks = sorted(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    c = chunks[6]
    w.path.write_bytes(w.path.read_bytes()[:c.chunk_start_offset + c.chunk_length // 2])
    assert not bag.mcap_readable(w.path)
    from rosbags.highlevel import AnyReaderError
    with pytest.raises(AnyReaderError, match="end magic"):
        _rosbags_read(bag_dir)

    report = bag.repair_bag(bag_dir)
    assert report["status"] == "repaired" and report["messages"] == 6 * 30
    assert bag.mcap_readable(w.path)
    got = _rosbags_read(bag_dir)
    assert [(topic, t) for topic, t, _m in got] == [(topic, t) for topic, t, _m in sent[:180]]
    assert [m.data for topic, _t, m in got if topic == "/glider/depth"] == [0.25 * k for k in range(60)]
    with open(w.path, "rb") as f:                                # the mcap package, with its summary
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_summary().statistics.message_count == 180
        assert sum(1 for _ in reader.iter_decoded_messages()) == 180
    info = bag.read_metadata(bag_dir)
    assert info["message_count"] == 180 == info["files"][0]["message_count"]
    assert {e["topic_metadata"]["name"]: e["message_count"] for e in info["topics_with_message_count"]} \
        == {"/glider/imu": 60, "/glider/depth": 60, "/glider/odom": 60}
    assert info["duration"]["nanoseconds"] == 59 * S // 10
    assert "glider_sim.repaired" in info["custom_data"]
    assert meta_before != (bag_dir / "metadata.yaml").read_text()
    assert not (bag_dir / ".repair").exists()
    assert bag.repair_bag(bag_dir)["status"] == "complete"      # a second repair changes nothing


def test_repair_of_a_complete_bag_changes_nothing(tmp_path):
    w, _ = _write_sample(tmp_path / "whole", seconds=2)
    before = w.path.read_bytes(), (tmp_path / "whole/metadata.yaml").read_text()
    assert bag.repair_bag(tmp_path / "whole") == {"bag": str(tmp_path / "whole"), "status": "complete",
                                                  "messages": None}
    assert (w.path.read_bytes(), (tmp_path / "whole/metadata.yaml").read_text()) == before


def test_bag_cli_info_and_repair(tmp_path, capsys):
    from glider_sim.cli.main import main
    w, _ = _write_sample(tmp_path / "b", seconds=3)
    w.path.write_bytes(w.path.read_bytes()[:-100])
    assert main(["bag", "info", str(tmp_path / "b")]) == 1          # not readable by other readers
    assert '"readable_by_mcap_readers": false' in capsys.readouterr().out
    assert main(["bag", "repair", str(tmp_path / "b")]) == 0
    assert "repaired: 90 messages on 3 topics" in capsys.readouterr().out
    assert main(["bag", "info", str(tmp_path / "b")]) == 0
    assert main(["bag", "repair", str(tmp_path / "nowhere")]) == 2
    assert "no bag at" in capsys.readouterr().err
