"""Repair of a bag cut short by a kill: every complete chunk rewritten with a summary."""
from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Dict

from mcap.records import Channel, Message, Schema

from glider_msgs_py.bag.layout import METADATA_FILE, PathLike
from glider_msgs_py.bag.reader import bag_files, iter_records, mcap_readable
from glider_msgs_py.bag.writer import BagWriter


def repair_bag(path: PathLike) -> Dict[str, object]:
    """Make a bag cut short (a SIGKILLed recording: no summary, no end magic, maybe a half-written
    chunk) readable by every MCAP reader: its schemas, channels and every message of its complete
    chunks are rewritten with a summary and the end magic, and metadata.yaml gets the true counts.
    A complete bag is left as it is. Returns what was done."""

    bag_dir = Path(path)
    files = bag_files(bag_dir)
    if bag_dir.is_file() or len(files) != 1:
        raise ValueError(f"{path}: repair takes a bag directory holding one .mcap file, found {files}")
    file = files[0]
    if mcap_readable(file):
        return {"bag": str(bag_dir), "status": "complete", "messages": None}
    tmp_dir = bag_dir / ".repair"
    if tmp_dir.exists():
        shutil.rmtree(tmp_dir)
    writer = BagWriter(tmp_dir, file_name=file.name)
    schemas: Dict[int, Schema] = {}
    topics: Dict[int, str] = {}
    for record in iter_records(file, strict=False):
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


