"""Decodes an MCAP file of ROS 2 messages with the official `mcap` and `mcap-ros2-support`
packages, for `crates/cli/tests/real_files.rs`.

Usage: python scripts/read_mcap.py FILE.mcap > messages.json

Every message is decoded from its CDR bytes through the `ros2msg` schema stored in the file
(so a wrong schema, a misaligned field or a wrong type fails here), and printed as JSON with the
fields terrawatt writes: the header, an OccupancyGrid's info and data, a GridMap's info, layers
and arrays, a Path's poses. Dev and
test tool only: the product does not depend on Python.
"""

import json
import math
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def pose(p):
    return {
        "position": [p.position.x, p.position.y, p.position.z],
        "orientation": [p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w],
    }


def header(h):
    return {"frame_id": h.frame_id, "sec": h.stamp.sec, "nanosec": h.stamp.nanosec}


def main(path: str) -> None:
    out = {"profile": None, "messages": []}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        out["profile"] = reader.get_header().profile
        for schema, channel, message, ros in reader.iter_decoded_messages():
            m = {
                "topic": channel.topic,
                "schema": schema.name,
                "schema_encoding": schema.encoding,
                "message_encoding": channel.message_encoding,
                "log_time": message.log_time,
                "sequence": message.sequence,
                "header": header(ros.header),
            }
            if schema.name == "nav_msgs/msg/OccupancyGrid":
                m["info"] = {
                    "resolution": ros.info.resolution,
                    "width": ros.info.width,
                    "height": ros.info.height,
                    "origin": pose(ros.info.origin),
                }
                m["data"] = list(ros.data)
            elif schema.name == "grid_map_msgs/msg/GridMap":
                m["info"] = {
                    "resolution": ros.info.resolution,
                    "length_x": ros.info.length_x,
                    "length_y": ros.info.length_y,
                    "pose": pose(ros.info.pose),
                }
                m["layers"] = list(ros.layers)
                m["basic_layers"] = list(ros.basic_layers)
                m["data"] = [
                    {
                        "dim": [{"label": d.label, "size": d.size, "stride": d.stride} for d in a.layout.dim],
                        "data_offset": a.layout.data_offset,
                        # NaN (no value) as null: JSON has no NaN.
                        "data": [None if math.isnan(x) else x for x in a.data],
                    }
                    for a in ros.data
                ]
                m["outer_start_index"] = ros.outer_start_index
                m["inner_start_index"] = ros.inner_start_index
            elif schema.name == "nav_msgs/msg/Path":
                m["poses"] = [{"header": header(p.header), **pose(p.pose)} for p in ros.poses]
            out["messages"].append(m)
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main(sys.argv[1])
