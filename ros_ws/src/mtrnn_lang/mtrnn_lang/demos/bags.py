"""ROS 2 bags (rosbag2, MCAP storage) written atomically and read back, through rosbags.

A bag is written into ``.partial/NAME/`` beside its destination and renamed to
``NAME/`` only when it is closed, so a bag on disk is complete or absent; an
interrupted write leaves its folder under ``.partial/``, which the next write
of that bag removes. Messages arrive already
serialised (CDR), from rclpy's ``serialize_message``, so the recorder node and
the in-process recording of `mtrnn-lang record` write the same bytes. rclpy
messages are converted to rosbags' own message classes and serialised by
rosbags: rclpy's ``serialize_message`` leaves trailing alignment bytes that
strict CDR readers (rosbags among them) reject. Code without ROS builds
rosbags messages with ``message`` (ROS's defaults for the fields it leaves out).
No rclpy here: ``to_rosbags`` reads an rclpy message through its own methods.
"""
from __future__ import annotations

import shutil
from pathlib import Path

from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

PARTIAL = '.partial'
_TYPESTORE = None


def typestore():
    """The ROS 2 Jazzy message definitions (shared, built once)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


class BagWriter:
    """Write one rosbag2 bag with MCAP storage; complete on ``close()``, absent if aborted."""

    def __init__(self, path: str | Path, metadata: dict[str, str] | None = None):
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f'{self.path} exists; a bag is never overwritten')
        self.tmp = self.path.parent / PARTIAL / self.path.name
        if self.tmp.exists():
            shutil.rmtree(self.tmp)  # left by an interrupted run
        self.tmp.parent.mkdir(parents=True, exist_ok=True)
        self._writer = Writer(self.tmp, version=Writer.VERSION_LATEST, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self.set_metadata(metadata or {})
        self._connections = {}

    def set_metadata(self, metadata: dict) -> None:
        """Store key/value strings in the bag's metadata (rosbag2 custom_data)."""
        for key, value in metadata.items():
            self._writer.set_custom_data(key, str(value))

    def write(self, topic: str, msgtype: str, stamp_ns: int, data: bytes) -> None:
        """Append serialised message ``data`` of ROS type ``msgtype`` (e.g. 'std_msgs/msg/String')."""
        conn = self._connections.get(topic)
        if conn is None:
            conn = self._connections[topic] = self._writer.add_connection(topic, msgtype, typestore=typestore())
        self._writer.write(conn, int(stamp_ns), data)

    def write_msg(self, topic: str, msg, stamp_ns: int) -> None:
        """Append a message object: a rosbags one (``message``) or an rclpy one."""
        if not hasattr(msg, '__msgtype__'):
            msg = to_rosbags(msg)
        self.write(topic, msg.__msgtype__, stamp_ns, typestore().serialize_cdr(msg, msg.__msgtype__))

    def close(self) -> Path:
        self._writer.close()
        self.tmp.replace(self.path)
        return self.path

    def abort(self) -> None:
        try:
            self._writer.close()
        finally:
            shutil.rmtree(self.tmp, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, *exc):
        if exc_type is None:
            self.close()
        else:
            self.abort()


_DTYPES = {'double': 'float64', 'float': 'float32', 'int8': 'int8', 'uint8': 'uint8', 'int16': 'int16',
           'uint16': 'uint16', 'int32': 'int32', 'uint32': 'uint32', 'int64': 'int64', 'uint64': 'uint64',
           'octet': 'uint8', 'boolean': 'bool', 'char': 'uint8'}


#: rosbags' numeric base types, stored as numpy arrays in array and sequence fields.
_NUMERIC = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32', 'uint32',
            'int64', 'uint64'}
_NUMPY = {'byte': 'uint8', 'char': 'uint8'}


def message(msgtype: str, **fields):
    """A rosbags message of ROS type ``msgtype`` (e.g. 'std_msgs/msg/String') without rclpy.

    Fields left out take ROS's defaults (0, '', empty sequences, nested defaults), as an
    rclpy message's constructor gives them; numbers in array fields become numpy arrays.
    """
    import numpy as np
    from rosbags.interfaces import Nodetype
    ts = typestore()
    if msgtype not in ts.fielddefs:
        raise KeyError(f'{msgtype}: not a ROS 2 Jazzy message type')
    values = {}
    for name, (kind, detail) in ts.fielddefs[msgtype][1]:
        if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            (sub_kind, sub), length = detail
            numeric = sub_kind == Nodetype.BASE and sub[0] in _NUMERIC
            if name in fields:
                value = fields.pop(name)
                values[name] = np.asarray(value, dtype=_NUMPY.get(sub[0], sub[0])) if numeric else list(value)
            elif numeric:
                values[name] = np.zeros(length if kind == Nodetype.ARRAY else 0, dtype=_NUMPY.get(sub[0], sub[0]))
            else:
                values[name] = [_default(sub_kind, sub) for _ in range(length if kind == Nodetype.ARRAY else 0)]
        else:
            values[name] = fields.pop(name) if name in fields else _default(kind, detail)
    if fields:
        raise TypeError(f'{msgtype} has no field {sorted(fields)[0]!r}')
    return ts.types[msgtype](**values)


def _default(kind, detail):
    from rosbags.interfaces import Nodetype
    if kind == Nodetype.NAME:
        return message(detail)
    base = detail[0]
    return '' if base == 'string' else False if base == 'bool' else 0.0 if base.startswith('float') else 0


def rclpy_typename(msg) -> str:
    """'pkg/msg/Name' of an rclpy message object."""
    t = type(msg)
    return f'{t.__module__.split(".")[0]}/msg/{t.__name__}'


def to_rosbags(msg):
    """The rosbags message equal to rclpy message ``msg`` (fields copied recursively)."""
    import numpy as np
    cls = typestore().types[rclpy_typename(msg)]
    fields = {}
    for name, ftype in msg.get_fields_and_field_types().items():
        value = getattr(msg, name)
        if hasattr(value, 'get_fields_and_field_types'):
            value = to_rosbags(value)
        elif ftype.startswith('sequence<') or ftype.endswith(']'):
            base = ftype[len('sequence<'):-1] if ftype.startswith('sequence<') else ftype[:ftype.index('[')]
            base = base.split(',')[0]
            if base in _DTYPES:
                value = np.asarray(value, dtype=_DTYPES[base])
            else:
                value = [to_rosbags(v) if hasattr(v, 'get_fields_and_field_types') else v for v in value]
        elif isinstance(value, bytes):  # rclpy keeps a single byte field as bytes
            value = value[0]
        fields[name] = value
    return cls(**fields)


def read_bag(path: str | Path, topics: list[str] | None = None):
    """Yield (topic, timestamp ns, message) from a bag, deserialised with rosbags' typestore.

    ``topics`` by name in any namespace: 'joint_states' or '/joint_states' also reads '/icub/joint_states'.
    """
    from icub_sim_bridge.names import Topic
    ts = typestore()
    with Reader(Path(path)) as reader:
        conns = [c for c in reader.connections if topics is None or any(Topic.matches(c.topic, t) for t in topics)]
        for conn, stamp, raw in reader.messages(connections=conns):
            yield conn.topic, stamp, ts.deserialize_cdr(raw, conn.msgtype)


def bag_metadata(path: str | Path) -> dict[str, str]:
    """The custom metadata a BagWriter stored (rosbag2's ``custom_data``; empty for bags from elsewhere)."""
    import yaml
    doc = yaml.safe_load((Path(path) / 'metadata.yaml').read_text())
    return {str(k): str(v) for k, v in (doc['rosbag2_bagfile_information'].get('custom_data') or {}).items()}
