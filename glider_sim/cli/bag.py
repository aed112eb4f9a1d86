"""`glider-sim bag info|repair BAG`: look at a recorded bag, or make a cut-short one readable."""
from __future__ import annotations

import json
import sys


def _guarded(verb):
    """A missing or malformed bag is an error message naming it, not a traceback."""
    def run(args) -> int:
        try:
            return verb(args)
        except (FileNotFoundError, ValueError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    return run


def _info(args) -> int:
    from glider_msgs_py.bag import bag_files, mcap_readable, read_bag
    messages = read_bag(args.bag)
    counts: dict[str, int] = {}
    for topic, _type, _t, _data in messages:
        counts[topic] = counts.get(topic, 0) + 1
    times = [m[2] for m in messages]
    files = bag_files(args.bag)
    out = {"bag": str(args.bag), "files": [str(f) for f in files],
           "readable_by_mcap_readers": all(mcap_readable(f) for f in files),
           "messages": len(messages), "start_s": min(times, default=0) / 1e9,
           "end_s": max(times, default=0) / 1e9, "topics": dict(sorted(counts.items()))}
    print(json.dumps(out, indent=2))
    return 0 if out["readable_by_mcap_readers"] else 1


def _repair(args) -> int:
    from glider_msgs_py.bag import repair_bag
    report = repair_bag(args.bag)
    if report["status"] == "complete":
        print(f"{args.bag}: complete already (summary and end magic present); left as it is")
    else:
        print(f"{args.bag}: repaired: {report['messages']} messages on {report['topics']} topics kept "
              f"(every complete chunk), summary and end magic written, metadata.yaml updated")
    return 0


def add_subcommands(sub) -> None:
    p = sub.add_parser("bag", help="inspect a recorded bag, or repair one cut short (SIGKILL)")
    verbs = p.add_subparsers(dest="verb", required=True)
    q = verbs.add_parser("info", help="messages per topic, time span, readable by other MCAP readers")
    q.add_argument("bag", help="bag directory or .mcap file")
    q.set_defaults(func=_guarded(_info))
    q = verbs.add_parser("repair", help="rewrite the complete chunks with a summary and the end magic")
    q.add_argument("bag", help="bag directory")
    q.set_defaults(func=_guarded(_repair))
