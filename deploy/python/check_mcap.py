#!/usr/bin/env python3
"""Reads an MCAP recording of `launcher drive` or `launcher sim --ros2` with the tools users
open ROS 2 bags with: the `mcap` reader and `mcap-ros2-support`'s decoder of `ros2msg`
schemas and CDR payloads.

    python3 deploy/python/check_mcap.py FILE.mcap

Prints JSON: per topic, its schema and message count, and every decoded `cmd_vel` as
[linear.x, angular.z], every `scan`'s first range and every `odom`'s [x, y], in log order.
Exits 1 if a message does not decode.
"""
import json
import math
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def main(path: str) -> int:
    topics = {}
    cmd_vel, scans, odoms = {}, {}, {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, ros in reader.iter_decoded_messages(log_time_order=True):
            t = topics.setdefault(channel.topic, {"schema": schema.name, "encoding": channel.message_encoding, "count": 0})
            t["count"] += 1
            if channel.topic.endswith("/cmd_vel"):
                cmd_vel.setdefault(channel.topic, []).append([ros.linear.x, ros.angular.z])
            elif channel.topic.endswith("/scan"):
                first = float(ros.ranges[0]) if len(ros.ranges) else None
                # JSON has no inf or NaN: those as their names.
                scans.setdefault(channel.topic, []).append(first if first is None or math.isfinite(first) else str(first))
            elif channel.topic.endswith("/odom"):
                odoms.setdefault(channel.topic, []).append([ros.pose.pose.position.x, ros.pose.pose.position.y])
    print(json.dumps({"topics": topics, "cmd_vel": cmd_vel, "scan_first_range": scans, "odom_xy": odoms}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
