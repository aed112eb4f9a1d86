"""rosbag2-compatible MCAP bags without rosbag2: message definitions, a chunk-flushing writer and a
reader that survives a recording killed mid-write.

Layout written (the rosbag2/Jazzy convention, readable by `ros2 bag info/play`, Foxglove and the
`mcap` tools)::

    <bag_dir>/metadata.yaml                 rosbag2_bagfile_information, version 9
    <bag_dir>/<basename(bag_dir)>_0.mcap     profile "ros2", schemas "ros2msg", messages "cdr"

Durability: the writer closes the open chunk, flushes and fsyncs the file as soon as a message's
log time is `chunk_period_s` or more past the first message of that chunk, so after a SIGKILL at
most `chunk_period_s` of log time is lost; `read_bag` reads such a file sequentially (no footer
needed) and stops cleanly at the first damaged record.

No rclpy at module level: `decode_bag` imports it when called.
"""
from __future__ import annotations

import functools
import importlib
import os
import re
import struct
import sys
import zlib
from pathlib import Path
from typing import Dict, Iterator, List, Optional, Tuple, Union

import yaml

PathLike = Union[str, "os.PathLike[str]"]

SEPARATOR = "=" * 80
PRIMITIVE_TYPES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
})
METADATA_FILE = "metadata.yaml"
METADATA_VERSION = 9
ROS_DISTRO = "jazzy"
LIBRARY = "glider_sim.bag"
DEFAULT_CHUNK_SIZE = 4 * 1024 * 1024
_INFINITE_NS = (1 << 63) - 1          # rosbag2's "infinite" duration: sec 9223372036 nsec 854775807


# ----------------------------------------------------------------------------- type names, .msg


def split_type(type_name: str) -> Tuple[str, str]:
    """'sensor_msgs/msg/Imu' or 'sensor_msgs/Imu' -> ('sensor_msgs', 'Imu')."""
    parts = type_name.strip().split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise ValueError(f"not a message type name: {type_name!r} (expected pkg/msg/Type)")


def full_type(type_name: str) -> str:
    """Canonical ROS 2 name: 'std_msgs/Header' -> 'std_msgs/msg/Header'."""
    pkg, name = split_type(type_name)
    return f"{pkg}/msg/{name}"


def _share_dirs() -> List[Path]:
    roots = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    roots.append(sys.prefix)
    out: List[Path] = []
    for root in roots:
        share = Path(root) / "share"
        if share not in out:
            out.append(share)
    return out


def _interface_file(pkg: str, name: str, ext: str) -> Path:
    for share in _share_dirs():
        path = share / pkg / "msg" / f"{name}.{ext}"
        if path.is_file():
            return path
    raise LookupError(f"no {ext} file for {pkg}/msg/{name} under {[str(s) for s in _share_dirs()]}")


@functools.lru_cache(maxsize=None)
def _msg_text(pkg: str, name: str) -> str:
    return _interface_file(pkg, name, "msg").read_text(encoding="utf-8")


_ARRAY = re.compile(r"\[[^\]]*\]$")
_BOUND = re.compile(r"<=\d+$")


def _field_dependencies(text: str, pkg: str) -> List[str]:
    """Sorted, de-duplicated 'pkg/Type' names of the non-primitive field types of a .msg text.
    Constants (`TYPE NAME=value`) have primitive types only, so they drop out as primitives."""
    deps = set()
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        base = _ARRAY.sub("", line.split()[0])
        base = _BOUND.sub("", base)              # string<=10, wstring<=5
        if base in PRIMITIVE_TYPES:
            continue
        if base == "Header":
            deps.add("std_msgs/Header")
        elif "/" in base:
            dep_pkg, dep_name = split_type(base)
            deps.add(f"{dep_pkg}/{dep_name}")
        else:
            deps.add(f"{pkg}/{base}")
    return sorted(deps)


@functools.lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """The complete `ros2msg` definition of a message type, as rosbag2 stores it in MCAP schemas:
    the type's own .msg text, then depth-first for each nested type not yet included (sorted per
    message, transitive, each once) a line of 80 '=', a line `MSG: pkg/Type`, and that .msg text."""
    pkg, name = split_type(type_name)
    seen = set()

    def expand(p: str, n: str, depth: int) -> str:
        if depth > 50:
            raise RecursionError(f"message definition of {type_name} nests too deep")
        text = _msg_text(p, n)
        out = text
        for dep in _field_dependencies(text, p):
            if dep in seen:
                continue
            seen.add(dep)
            dp, dn = split_type(dep)
            out += f"\n{SEPARATOR}\nMSG: {dep}\n" + expand(dp, dn, depth + 1)
        return out

    return expand(pkg, name, 0)


@functools.lru_cache(maxsize=None)
def starts_with_stamp(type_name: str) -> bool:
    """True when the type's first field is a std_msgs/Header or a builtin_interfaces/Time, so its
    serialized CDR begins with a time stamp (rosgraph_msgs/Clock, sensor_msgs/Imu, std_msgs/Header...)."""
    if full_type(type_name) in ("std_msgs/msg/Header", "builtin_interfaces/msg/Time"):
        return True
    pkg, name = split_type(type_name)
    for line in _msg_text(pkg, name).splitlines():
        line = line.split("#", 1)[0].strip()
        if not line or "=" in line.split()[-1] or (len(line.split()) > 2 and line.split()[2].startswith("=")):
            continue                                   # blank, comment or constant
        field_type = line.split()[0]
        return field_type in ("Header", "std_msgs/Header", "builtin_interfaces/Time", "time")
    return False


def stamp_ns(serialized: bytes) -> int:
    """The leading time stamp of a CDR message (after the 4-byte encapsulation header)."""
    little = serialized[1] == 1                        # encapsulation CDR_LE = 0x0001
    sec = int.from_bytes(serialized[4:8], "little" if little else "big", signed=True)
    nanosec = int.from_bytes(serialized[8:12], "little" if little else "big")
    return sec * 1_000_000_000 + nanosec


@functools.lru_cache(maxsize=None)
def type_description_hash(type_name: str) -> str:
    """The RIHS01 type hash that rosidl generated next to the .msg (`<Type>.json`), or ''."""
    pkg, name = split_type(type_name)
    try:
        import json
        data = json.loads(_interface_file(pkg, name, "json").read_text(encoding="utf-8"))
        wanted = full_type(type_name)
        for entry in data.get("type_hashes", []):
            if entry.get("type_name") == wanted:
                return str(entry.get("hash_string", ""))
    except (LookupError, OSError, ValueError):
        pass
    return ""


def message_class(type_name: str):
    """'sensor_msgs/msg/Imu' -> the generated Python class sensor_msgs.msg.Imu."""
    pkg, name = split_type(type_name)
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


# ----------------------------------------------------------------------------- QoS as rosbag2 writes it


def _duration_dict(ns: int) -> Dict[str, int]:
    ns = int(ns)
    if ns <= 0 or ns >= _INFINITE_NS:
        ns = _INFINITE_NS                       # 0 = rmw default = infinite
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def qos_to_dict(qos) -> Dict[str, object]:
    """An rclpy QoSProfile as one entry of rosbag2's (v9) offered_qos_profiles list."""
    def policy(value) -> str:
        return getattr(value, "name", str(value)).lower()

    return {
        "history": policy(qos.history),
        "depth": int(qos.depth),
        "reliability": policy(qos.reliability),
        "durability": policy(qos.durability),
        "deadline": _duration_dict(qos.deadline.nanoseconds),
        "lifespan": _duration_dict(qos.lifespan.nanoseconds),
        "liveliness": policy(qos.liveliness),
        "liveliness_lease_duration": _duration_dict(qos.liveliness_lease_duration.nanoseconds),
        "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions),
    }


def qos_list(offered_qos_profiles) -> List[Dict[str, object]]:
    """A topic's offered_qos_profiles (YAML text, rosbag2 dicts or rclpy QoSProfiles) as dicts."""
    if offered_qos_profiles is None or offered_qos_profiles == "":
        return []
    if isinstance(offered_qos_profiles, str):
        loaded = yaml.safe_load(offered_qos_profiles)
        return list(loaded or [])
    out = []
    for q in offered_qos_profiles:
        out.append(dict(q) if isinstance(q, dict) else qos_to_dict(q))
    return out


def _qos_string(profiles: List[Dict[str, object]]) -> str:
    return yaml.safe_dump(profiles, sort_keys=False, default_flow_style=False).strip() if profiles else ""


# ----------------------------------------------------------------------------- writer

# MCAP records written on the hot path, packed directly (the `mcap` package's Writer builds each
# record field by field in Python and makes a new compressor per chunk: with one chunk per 1 s
# tick that was most of the recorder's CPU). Layouts: https://mcap.dev/spec
_MESSAGE = struct.Struct("<BQHIQQ")       # opcode, length, channel id, sequence, log time, publish time
# opcode, length, start, end, uncompressed size, crc, len(compression)
_CHUNK = struct.Struct("<BQQQQII")
_OP_MESSAGE, _OP_CHUNK, _OP_MESSAGE_INDEX = 0x05, 0x06, 0x07
_COMPRESSIONS = ("zstd", "lz4", "none", "")


class _Topic:
    __slots__ = ("name", "type_name", "channel_id", "qos", "type_hash", "count", "sequence")

    def __init__(self, name, type_name, channel_id, qos, type_hash):
        self.name, self.type_name, self.channel_id = name, type_name, channel_id
        self.qos, self.type_hash = qos, type_hash
        self.count = 0
        self.sequence = 0


class BagWriter:
    """Writes one rosbag2 bag directory holding a single MCAP file.

    `add_topic(topic, type_name)` registers the schema (once per type) and the channel;
    `write(topic, serialized, log_time_ns)` appends one CDR message. A chunk (compressed, followed
    by its message indexes) is written out in one write when a message's log time is
    `chunk_period_s` or more past the open chunk's first message (or the chunk holds `chunk_size`
    bytes), so unflushed data never spans more than `chunk_period_s` of log time. Schemas and
    channels go to the data section as they are registered. `close()` (idempotent) writes the
    MCAP summary (schemas, channels, statistics, chunk indexes, summary offsets) and footer and
    the final metadata.yaml; a provisional one (zero counts) is written at open."""

    def __init__(self, bag_dir: PathLike, chunk_period_s: float = 1.0,
                 chunk_size: int = DEFAULT_CHUNK_SIZE, compression: str = "zstd", fsync: bool = False,
                 file_name: Optional[str] = None):
        from mcap.data_stream import RecordBuilder
        from mcap.records import Header

        if chunk_period_s <= 0:
            raise ValueError("chunk_period_s must be > 0")
        if compression not in _COMPRESSIONS:
            raise ValueError(f"compression must be one of {_COMPRESSIONS}, got {compression!r}")
        self.bag_dir = Path(bag_dir)
        self.bag_dir.mkdir(parents=True, exist_ok=True)
        name = self.bag_dir.resolve().name or "bag"
        self.file_name = file_name or f"{name}_0.mcap"
        self.custom_data: Dict[str, str] = {}           # rosbag2 custom_data of the final metadata
        self.path = self.bag_dir / self.file_name
        if self.path.exists():
            raise FileExistsError(f"{self.path} exists already, not overwriting")
        self.chunk_period_ns = int(round(chunk_period_s * 1e9))
        self.chunk_size = int(chunk_size)
        self.fsync = fsync
        self.compression = "" if compression == "none" else compression
        if self.compression == "zstd":
            import zstandard
            self._compress = zstandard.ZstdCompressor().compress     # one context, reused
        elif self.compression == "lz4":
            import lz4.frame
            self._compress = lz4.frame.compress
        else:
            self._compress = bytes
        self._stream = open(self.path, "wb")
        self._pos = 0                                  # bytes written to the file so far
        self._schemas: Dict[str, int] = {}
        self._schema_records: List[object] = []
        self._channel_records: List[object] = []
        self._topics: Dict[str, _Topic] = {}
        self._chunk_parts: List[bytes] = []            # the open chunk's records, uncompressed
        self._chunk_index: Dict[int, List[int]] = {}   # channel -> [log time, offset, log time, ...]
        self._chunk_messages = 0
        self._chunk_bytes = 0
        self._chunk_min = 0
        self._chunk_max = 0
        self._chunk_indexes: List[tuple] = []          # per written chunk, for the summary
        self.message_count = 0
        self.start_ns: Optional[int] = None
        self.end_ns: Optional[int] = None
        self.chunks_flushed = 0
        self.closed = False
        self._RecordBuilder = RecordBuilder
        self._out(b"\x89MCAP0\r\n", Header(profile="ros2", library=LIBRARY))
        self._write_metadata(provisional=True)
        self._fsync()

    # -- registration
    def add_topic(self, topic: str, type_name: str, offered_qos_profiles=None,
                  definition: Optional[Tuple[str, bytes]] = None) -> None:
        """Register `topic` with its type ('pkg/msg/Type'); again with the same type is a no-op.
        `offered_qos_profiles`: rclpy QoSProfiles, rosbag2-style dicts or a YAML string (or None).
        `definition`: the schema's (encoding, data) to store instead of the installed .msg text."""
        from mcap.records import Channel, Schema
        self._check_open()
        type_name = full_type(type_name)
        known = self._topics.get(topic)
        if known is not None:
            if known.type_name != type_name:
                raise ValueError(f"{topic} already registered as {known.type_name}, not {type_name}")
            return
        schema_id = self._schemas.get(type_name)
        if schema_id is None:
            if definition is not None:
                encoding, data = definition
            else:
                try:
                    data, encoding = message_definition(type_name).encode("utf-8"), "ros2msg"
                except (LookupError, ValueError, RecursionError):
                    data, encoding = b"", ""         # unknown definition: schema without data
            schema_id = len(self._schemas) + 1
            schema = Schema(id=schema_id, name=type_name, encoding=encoding, data=data)
            self._schemas[type_name] = schema_id
            self._schema_records.append(schema)
            self._out(schema)
        qos = qos_list(offered_qos_profiles)
        type_hash = type_description_hash(type_name)
        metadata = {"offered_qos_profiles": _qos_string(qos)}
        if type_hash:
            metadata["topic_type_hash"] = type_hash
        channel = Channel(id=len(self._topics) + 1, topic=topic, message_encoding="cdr",
                          schema_id=schema_id, metadata=metadata)
        self._channel_records.append(channel)
        self._out(channel)                           # before any chunk holding its messages
        self._topics[topic] = _Topic(topic, type_name, channel.id, qos, type_hash)

    @property
    def topics(self) -> Dict[str, str]:
        return {t.name: t.type_name for t in self._topics.values()}

    def topic_counts(self) -> Dict[str, int]:
        return {t.name: t.count for t in self._topics.values()}

    # -- data
    def write(self, topic: str, serialized: bytes, log_time_ns: int,
              publish_time_ns: Optional[int] = None) -> None:
        self._check_open()
        entry = self._topics.get(topic)
        if entry is None:
            raise KeyError(f"topic {topic} not registered: call add_topic first")
        t = int(log_time_ns)
        if self._chunk_messages and (max(t, self._chunk_max) - min(t, self._chunk_min)
                                     >= self.chunk_period_ns):
            self.flush()
        data = serialized if type(serialized) is bytes else bytes(serialized)
        channel = entry.channel_id
        self._chunk_parts.append(_MESSAGE.pack(
            _OP_MESSAGE, 22 + len(data), channel, entry.sequence & 0xFFFFFFFF, t,
            t if publish_time_ns is None else int(publish_time_ns)))
        self._chunk_parts.append(data)
        index = self._chunk_index.get(channel)
        if index is None:
            self._chunk_index[channel] = [t, self._chunk_bytes]
        else:
            index += (t, self._chunk_bytes)
        entry.sequence += 1
        entry.count += 1
        self.message_count += 1
        if self._chunk_messages == 0:
            self._chunk_min = self._chunk_max = t
            if self.start_ns is None:
                self.start_ns = self.end_ns = t
        elif t < self._chunk_min:
            self._chunk_min = t
        elif t > self._chunk_max:
            self._chunk_max = t
        self.start_ns = min(self.start_ns, t)
        self.end_ns = max(self.end_ns, t)
        self._chunk_messages += 1
        self._chunk_bytes += len(data) + 31          # message record overhead
        if self._chunk_bytes >= self.chunk_size:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk (if it holds messages): write it and its message indexes out to
        the OS in one write."""
        self._check_open()
        if self._chunk_messages:
            self.chunks_flushed += 1
            raw = b"".join(self._chunk_parts)
            data = self._compress(raw)
            compression = self.compression.encode()
            head = _CHUNK.pack(_OP_CHUNK, 8 * 3 + 4 + 4 + len(compression) + 8 + len(data),
                               self._chunk_min, self._chunk_max, len(raw), zlib.crc32(raw),
                               len(compression))
            chunk = [head, compression, len(data).to_bytes(8, "little"), data]
            chunk_length = len(head) + len(compression) + 8 + len(data)
            offsets = {}
            index_start = self._pos + chunk_length
            at = index_start
            for channel, entries in self._chunk_index.items():
                offsets[channel] = at
                n = len(entries)                     # 2 numbers per message
                record = struct.pack(f"<BQHI{n}Q", _OP_MESSAGE_INDEX, 6 + 8 * n, channel, 8 * n, *entries)
                chunk.append(record)
                at += len(record)
            self._chunk_indexes.append((self._chunk_min, self._chunk_max, self._pos, chunk_length,
                                        offsets, at - index_start, len(data), len(raw)))
            self._stream.write(b"".join(chunk))
            self._pos = at
            self._chunk_parts = []
            self._chunk_index = {}
            self._chunk_messages = 0
            self._chunk_bytes = 0
        self._fsync()

    def close(self) -> None:
        """Finish the MCAP (summary, footer) and write the final metadata.yaml. Idempotent."""
        if self.closed:
            return
        try:
            self.flush()
        finally:
            self.closed = True
        try:
            self._write_summary()
            self._stream.flush()
            os.fsync(self._stream.fileno())
        finally:
            self._stream.close()
            self._write_metadata(provisional=False)

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- internals
    def _check_open(self) -> None:
        if self.closed:
            raise ValueError(f"bag {self.bag_dir} is closed")

    def _fsync(self) -> None:
        """Hand the bytes to the OS (enough to survive SIGKILL); fsync too only if asked (power loss)."""
        self._stream.flush()
        if self.fsync:
            os.fsync(self._stream.fileno())

    def _out(self, *records) -> None:
        """Write records (mcap.records objects, or raw bytes) to the data section."""
        builder = self._RecordBuilder()
        for record in records:
            if isinstance(record, bytes):
                builder.write(record)
            else:
                record.write(builder)
        data = builder.end()
        self._stream.write(data)
        self._pos += len(data)

    def _write_summary(self) -> None:
        """DataEnd, then the summary section as mcap's own Writer lays it out, footer, magic."""
        from collections import defaultdict

        from mcap.opcode import Opcode
        from mcap.records import ChunkIndex, DataEnd, Footer, Statistics, SummaryOffset

        self._out(DataEnd(data_section_crc=0))
        summary_start = self._pos
        builder = self._RecordBuilder()
        counts = defaultdict(int, {t.channel_id: t.count for t in self._topics.values()})
        statistics = Statistics(
            message_count=self.message_count, schema_count=len(self._schemas),
            channel_count=len(self._topics), attachment_count=0, metadata_count=0,
            chunk_count=len(self._chunk_indexes), message_start_time=self.start_ns or 0,
            message_end_time=self.end_ns or 0, channel_message_counts=counts)
        chunk_indexes = [ChunkIndex(message_start_time=a, message_end_time=b, chunk_start_offset=c,
                                    chunk_length=d, message_index_offsets=e, message_index_length=f,
                                    compression=self.compression, compressed_size=g,
                                    uncompressed_size=h)
                         for a, b, c, d, e, f, g, h in self._chunk_indexes]
        offsets = []
        for opcode, group in ((Opcode.SCHEMA, self._schema_records), (Opcode.CHANNEL, self._channel_records),
                              (Opcode.STATISTICS, [statistics]), (Opcode.CHUNK_INDEX, chunk_indexes)):
            start = builder.count
            for record in group:
                record.write(builder)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + start,
                                         group_length=builder.count - start))
        summary_offset_start = summary_start + builder.count
        for offset in offsets:
            offset.write(builder)
        summary = builder.end()
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, summary_offset_start),
                         zlib.crc32(summary))
        self._stream.write(summary)
        self._pos += len(summary)
        self._out(Footer(summary_start=summary_start, summary_offset_start=summary_offset_start,
                         summary_crc=crc), b"\x89MCAP0\r\n")

    def _write_metadata(self, provisional: bool) -> None:
        start = 0 if provisional or self.start_ns is None else self.start_ns
        duration = 0 if provisional or self.start_ns is None else self.end_ns - self.start_ns
        count = 0 if provisional else self.message_count
        info = {
            "version": METADATA_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {"topic_metadata": {"name": t.name, "type": t.type_name,
                                    "serialization_format": "cdr",
                                    "offered_qos_profiles": t.qos,
                                    "type_description_hash": t.type_hash},
                 "message_count": 0 if provisional else t.count}
                for t in self._topics.values()],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.file_name],
            "files": [{"path": self.file_name,
                       "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration},
                       "message_count": count}],
            # rosbag2's custom_data is a string map; the provisional file says so explicitly
            "custom_data": {"glider_sim.recording": "incomplete"} if provisional else self.custom_data,
            "ros_distro": ROS_DISTRO,
        }
        text = yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False,
                              default_flow_style=False)
        tmp = self.bag_dir / f".{METADATA_FILE}.tmp"
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.bag_dir / METADATA_FILE)


# ----------------------------------------------------------------------------- reader

BagMessage = Tuple[str, str, int, bytes]


class BagDamaged(Exception):
    """Raised by the strict reader when a file ends early or holds a damaged record."""


def bag_files(path: PathLike) -> List[Path]:
    """The .mcap files of a bag: the path itself if it is a file, else the files listed in the
    directory's metadata.yaml (or every *.mcap there, sorted)."""
    p = Path(path)
    if p.is_file():
        return [p]
    if not p.is_dir():
        raise FileNotFoundError(f"no bag at {p}")
    meta = p / METADATA_FILE
    if meta.is_file():
        try:
            info = (yaml.safe_load(meta.read_text(encoding="utf-8")) or {}).get(
                "rosbag2_bagfile_information", {})
            files = [p / rel for rel in info.get("relative_file_paths", [])]
            if files and all(f.is_file() for f in files):
                return files
        except (yaml.YAMLError, AttributeError, OSError):
            pass
    files = sorted(p.glob("*.mcap"))
    if not files:
        raise FileNotFoundError(f"no .mcap file in {p}")
    return files


def _records(path: Path, strict: bool) -> Iterator[object]:
    """The mcap records of one file in file order, chunks broken up into their records, read
    sequentially (a footer is not needed). At the first incomplete or damaged record: stop (or
    raise BagDamaged when strict). A chunk cut short by a kill is rejected whole (CRC)."""
    from mcap.records import Chunk, Footer
    from mcap.stream_reader import StreamReader, breakup_chunk

    with open(path, "rb") as f:
        records = StreamReader(f, emit_chunks=True, record_size_limit=1 << 32).records
        while True:
            try:
                record = next(records)
                inner = breakup_chunk(record, validate_crc=True) if isinstance(record, Chunk) else [record]
            except StopIteration:
                return
            except Exception as exc:          # EndOfFile, struct.error, zstd/CRC errors, ...
                if strict:
                    raise BagDamaged(f"{path}: {type(exc).__name__}: {exc}") from exc
                return
            yield from inner
            if isinstance(record, Footer):
                return


def _scan_file(path: Path, strict: bool, channels_out: Dict[str, str]) -> Iterator[BagMessage]:
    """Messages of one MCAP file in file order (see _records)."""
    from mcap.records import Channel, Message, Schema

    schemas: Dict[int, str] = {}
    channels: Dict[int, Tuple[str, str]] = {}
    for record in _records(path, strict):
        if isinstance(record, Schema):
            schemas[record.id] = record.name
        elif isinstance(record, Channel):
            type_name = schemas.get(record.schema_id, "")
            channels[record.id] = (record.topic, type_name)
            channels_out.setdefault(record.topic, type_name)
        elif isinstance(record, Message):
            topic, type_name = channels.get(record.channel_id, (None, None))
            if topic is None:
                if strict:
                    raise BagDamaged(f"{path}: message on unknown channel {record.channel_id}")
                return
            yield topic, type_name, int(record.log_time), bytes(record.data)


def mcap_readable(path: PathLike) -> bool:
    """True when the file has its summary, footer and end magic: what readers that seek (the
    `mcap` package's make_reader, rosbags, rosbag2) need to open it."""
    from mcap.reader import SeekingReader
    try:
        with open(path, "rb") as f:
            return SeekingReader(f).get_summary() is not None
    except Exception:
        return False


def repair_bag(path: PathLike) -> Dict[str, object]:
    """Make a bag cut short (a SIGKILLed recording: no summary, no end magic, maybe a half-written
    chunk) readable by every MCAP reader: its schemas, channels and every message of its complete
    chunks are rewritten with a summary and the end magic, and metadata.yaml gets the true counts.
    A complete bag is left as it is. Returns what was done."""
    from mcap.records import Channel, Message, Schema

    bag_dir = Path(path)
    files = bag_files(bag_dir)
    if bag_dir.is_file() or len(files) != 1:
        raise ValueError(f"{path}: repair takes a bag directory holding one .mcap file, found {files}")
    file = files[0]
    if mcap_readable(file):
        return {"bag": str(bag_dir), "status": "complete", "messages": None}
    tmp_dir = bag_dir / ".repair"
    if tmp_dir.exists():
        import shutil
        shutil.rmtree(tmp_dir)
    writer = BagWriter(tmp_dir, file_name=file.name)
    schemas: Dict[int, Schema] = {}
    topics: Dict[int, str] = {}
    for record in _records(file, strict=False):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel) and record.schema_id in schemas:
            schema = schemas[record.schema_id]
            writer.add_topic(record.topic, schema.name, record.metadata.get("offered_qos_profiles", ""),
                             definition=(schema.encoding, bytes(schema.data)))
            topics[record.id] = record.topic
        elif isinstance(record, Message) and record.channel_id in topics:
            writer.write(topics[record.channel_id], bytes(record.data), record.log_time, record.publish_time)
    writer.custom_data = {"glider_sim.repaired": "recording cut short; every complete chunk kept"}
    size_before = file.stat().st_size
    writer.close()
    os.replace(writer.path, file)
    os.replace(tmp_dir / METADATA_FILE, bag_dir / METADATA_FILE)
    tmp_dir.rmdir()
    return {"bag": str(bag_dir), "status": "repaired", "messages": writer.message_count,
            "topics": len(writer.topics), "bytes_before": size_before, "bytes_after": file.stat().st_size}


def _read(path: PathLike, strict: bool) -> Tuple[List[BagMessage], Dict[str, str]]:
    topics: Dict[str, str] = {}
    messages: List[BagMessage] = []
    for file in bag_files(path):
        messages.extend(_scan_file(file, strict, topics))
    messages.sort(key=lambda m: m[2])              # stable: file order among equal log times
    return messages, topics


def read_bag(path: PathLike, strict: bool = False) -> List[BagMessage]:
    """[(topic, type_name, log_time_ns, serialized CDR bytes)] in log-time order, from a bag
    directory or one .mcap file. A file truncated by a kill yields every message of its complete
    chunks (strict=True raises BagDamaged instead)."""
    return _read(path, strict)[0]


def bag_topics(path: PathLike) -> Dict[str, str]:
    """{topic: type_name} of every channel found in the bag (readable part of it)."""
    return _read(path, False)[1]


def decode_bag(path: PathLike, strict: bool = False) -> List[Tuple[str, str, int, object]]:
    """Like read_bag, with each message deserialized into its generated rclpy class."""
    from rclpy.serialization import deserialize_message

    classes: Dict[str, object] = {}
    out = []
    for topic, type_name, log_time, data in read_bag(path, strict):
        cls = classes.get(type_name)
        if cls is None:
            cls = classes[type_name] = message_class(type_name)
        out.append((topic, type_name, log_time, deserialize_message(data, cls)))
    return out


def read_metadata(path: PathLike) -> dict:
    """The rosbag2_bagfile_information mapping of a bag directory's metadata.yaml."""
    text = (Path(path) / METADATA_FILE).read_text(encoding="utf-8")
    return yaml.safe_load(text)["rosbag2_bagfile_information"]


__all__ = [
    "BagDamaged", "BagWriter", "bag_files", "bag_topics", "decode_bag", "full_type",
    "mcap_readable", "message_class", "message_definition", "qos_list", "qos_to_dict", "read_bag",
    "read_metadata", "repair_bag", "split_type", "type_description_hash",
]
