"""Message definitions for the MCAP `ros2msg` schemas, read from the installed .msg files; type names,
header stamps and the generated message classes."""
from __future__ import annotations

import functools
import importlib
import json
import os
import re
import sys
from pathlib import Path
from typing import List, Tuple

SEPARATOR = "=" * 80
PRIMITIVE_TYPES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
})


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


def interface_file(pkg: str, name: str, ext: str) -> Path:
    for share in _share_dirs():
        path = share / pkg / "msg" / f"{name}.{ext}"
        if path.is_file():
            return path
    raise LookupError(f"no {ext} file for {pkg}/msg/{name} under {[str(s) for s in _share_dirs()]}")


@functools.lru_cache(maxsize=None)
def _msg_text(pkg: str, name: str) -> str:
    return interface_file(pkg, name, "msg").read_text(encoding="utf-8")


_ARRAY = re.compile(r"\[[^\]]*\]$")
_BOUND = re.compile(r"<=\d+$")


def field_dependencies(text: str, pkg: str) -> List[str]:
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
        for dep in field_dependencies(text, p):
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
        data = json.loads(interface_file(pkg, name, "json").read_text(encoding="utf-8"))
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


