"""Reading bags, also bags cut short by a kill: sequential MCAP records up to the first damaged one."""
from __future__ import annotations

from pathlib import Path
from typing import Dict, Iterator, List, Tuple

import yaml
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Footer, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from glider_msgs_py.bag.layout import METADATA_FILE, PathLike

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


def iter_records(path: Path, strict: bool) -> Iterator[object]:
    """The mcap records of one file in file order, chunks broken up into their records, read
    sequentially (a footer is not needed). At the first incomplete or damaged record: stop (or
    raise BagDamaged when strict). A chunk cut short by a kill is rejected whole (CRC)."""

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

    schemas: Dict[int, str] = {}
    channels: Dict[int, Tuple[str, str]] = {}
    for record in iter_records(path, strict):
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
    try:
        with open(path, "rb") as f:
            return SeekingReader(f).get_summary() is not None
    except Exception:
        return False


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


def read_metadata(path: PathLike) -> dict:
    """The rosbag2_bagfile_information mapping of a bag directory's metadata.yaml."""
    text = (Path(path) / METADATA_FILE).read_text(encoding="utf-8")
    return yaml.safe_load(text)["rosbag2_bagfile_information"]


