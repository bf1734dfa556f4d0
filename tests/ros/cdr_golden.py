"""Golden CDR bytes from rclpy for the msgs crate's tests.

Reads JSON lines `{"type": "pkg/msg/Type", "value": {...}}` on stdin (field names as in the
.msg files), fills the rclpy message, and prints `serialize_message(msg).hex()` per line. With
`--share`, prints the interface share directory of the installed packages instead.
"""

import importlib
import json
import os
import sys

os.environ.setdefault("ROS_DISTRO", "jazzy")

from rclpy.serialization import serialize_message  # noqa: E402


def message_class(type_name):
    package, kind, name = type_name.split("/")
    module = importlib.import_module(f"{package}.{kind}")
    for suffix, part in (("_Request", "Request"), ("_Response", "Response")):
        if kind == "srv" and name.endswith(suffix):
            return getattr(getattr(module, name[: -len(suffix)]), part)
    return getattr(module, name)


def element_class(field_type):
    # 'sequence<pkg/Type>' or 'pkg/Type[N]' -> class, or None for primitives
    inner = field_type
    if inner.startswith("sequence<"):
        inner = inner[len("sequence<"):-1]
    inner = inner.split("[")[0]
    if "/" not in inner:
        return None
    package, name = inner.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def fill(msg, value):
    types = msg.get_fields_and_field_types()
    for field, field_type in types.items():
        if field not in value:
            raise KeyError(f"{type(msg).__name__}.{field} missing in the JSON sample")
        v = value[field]
        cls = element_class(field_type)
        if cls is None:
            if field_type in ("sequence<uint8>", "sequence<octet>"):
                v = bytes(v)
            elif field_type == "octet":
                # `byte` fields take a bytes object of length 1 in rclpy.
                v = bytes([v])
            setattr(msg, field, v)
        elif isinstance(v, list):
            items = []
            for item in v:
                m = cls()
                fill(m, item)
                items.append(m)
            setattr(msg, field, items)
        else:
            fill(getattr(msg, field), v)
    # rosidl's placeholder member of empty structs is not visible from Python.
    extra = set(value) - set(types) - {"structure_needs_at_least_one_member"}
    if extra:
        raise KeyError(f"{type(msg).__name__} has no fields {sorted(extra)}")


def main():
    if "--share" in sys.argv:
        # The wheels install each package's share/ under the environment's prefix.
        print(os.path.join(sys.prefix, "share"))
        return
    for line in sys.stdin:
        if not line.strip():
            continue
        request = json.loads(line)
        msg = message_class(request["type"])()
        fill(msg, request["value"])
        print(serialize_message(msg).hex(), flush=True)


if __name__ == "__main__":
    main()
