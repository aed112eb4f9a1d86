"""The chunk-flushing MCAP writer of one rosbag2 bag directory."""
from __future__ import annotations

import os
import struct
import zlib
from collections import defaultdict
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import yaml
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import Channel, ChunkIndex, DataEnd, Footer, Header, Schema, Statistics, SummaryOffset

from glider_msgs_py.bag.definitions import full_type, message_definition, type_description_hash
from glider_msgs_py.bag.layout import (
    DEFAULT_CHUNK_SIZE,
    LIBRARY,
    METADATA_FILE,
    METADATA_VERSION,
    ROS_DISTRO,
    PathLike,
)
from glider_msgs_py.bag.qos import qos_list, qos_yaml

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
        metadata = {"offered_qos_profiles": qos_yaml(qos)}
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

