"""rosbag2 directories with MCAP storage, written and recovered with ``rosbags`` (no rclpy).

What the ``bag_recorder`` node and the ``bag_recover`` tool share:

- :class:`ChunkedBagWriter`: rosbags' :class:`~rosbags.rosbag2.Writer` in Jazzy's format
  (metadata version 8, type hashes, :data:`BAG_VERSION`), MCAP storage, with a chunk size of
  our choosing. rosbags' MCAP writer keeps the current chunk in memory and writes it when it
  passes 1 MiB; each chunk written here is also flushed to the operating system (not fsync'ed),
  so a process that is killed (SIGKILL, a crash) leaves a file whose complete chunks are there.
  A kill loses the chunk in memory: at most ``chunk_size`` bytes, or ``max_chunk_age``
  seconds when that is set (:meth:`ChunkedBagWriter.close_chunk_if_older`).
- :func:`scan_mcap`: every message of an MCAP file, also of one that has no summary and no
  footer (the recording was killed): the records are read in order up to the last complete
  chunk, with the ``mcap`` library's stream reader.
- :func:`recover_bag`: a killed recording rewritten as a complete bag (an MCAP file with its
  index and summary, and ``metadata.yaml``) that rosbags' ``AnyReader`` and ``ros2 bag`` read.

rosbags writes the same timestamp into an MCAP message's ``log_time`` and ``publish_time``:
the recorder's reception time.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.metadata import parse_qos
from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

BAG_VERSION = 8
"""rosbag2 metadata version written: Jazzy reads it (type hashes, QoS as a YAML string)."""

ROSBAGS_CHUNK_SIZE = 2**20
"""rosbags' own chunk size, bytes: a chunk is written once it passes this."""

MIN_CHUNK_SIZE = 4096
"""The smallest chunk size allowed, bytes (an MCAP chunk and its index cost about 100 bytes)."""

QOS_METADATA_KEY = "offered_qos_profiles"


def jazzy_typestore() -> Typestore:
    """Return rosbags' store of the message types of ROS 2 Jazzy."""
    return get_typestore(Stores.ROS2_JAZZY)


class _ChunkedMcapStorage(McapWriter):
    """rosbags' MCAP storage with a smaller chunk size and a flush after every chunk."""

    def __init__(self, path: Path, compression: object, *, chunk_size: int) -> None:
        super().__init__(path, compression)
        self.chunk_size = chunk_size
        self.chunk_opened = time.monotonic()
        self.chunks_written = 0

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        if not self.chunk.msgs:
            self.chunk_opened = time.monotonic()
        super().write(connection, timestamp, data)  # closes the chunk itself past 1 MiB
        if self.chunk.bio.tell() > self.chunk_size:
            self.close_chunk()

    def close_chunk(self) -> None:
        super().close_chunk()
        self.bio.flush()  # the chunk and its message index reach the OS: a kill keeps them
        self.chunks_written += 1


class ChunkedBagWriter(Writer):
    """A rosbag2 writer (rosbags) in Jazzy's format with MCAP chunks of ``chunk_size`` bytes.

    Parameters
    ----------
    path : path-like
        The bag directory to create; it must not exist. The MCAP file in it is
        ``<name>.mcap`` after the directory's name.
    chunk_size : int, bytes
        A chunk is written (and flushed) once it holds more than this, in
        [:data:`MIN_CHUNK_SIZE`, :data:`ROSBAGS_CHUNK_SIZE`]: rosbags writes every chunk that
        passes 1 MiB whatever this says.

    Raises
    ------
    ValueError
        If ``chunk_size`` is outside the allowed range.
    rosbags.rosbag2.WriterError
        If ``path`` exists (from :meth:`open` on, as rosbags' writer).
    """

    def __init__(self, path: Path | str, *, chunk_size: int = ROSBAGS_CHUNK_SIZE) -> None:
        if not MIN_CHUNK_SIZE <= chunk_size <= ROSBAGS_CHUNK_SIZE:
            raise ValueError(f"chunk_size = {chunk_size!r} is outside [{MIN_CHUNK_SIZE}, "
                             f"{ROSBAGS_CHUNK_SIZE}] bytes")
        super().__init__(path, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
        # rosbags makes its storage from this mapping (a class attribute); ours takes the size.
        self.STORAGE_PLUGINS = {
            StoragePlugin.MCAP: partial(_ChunkedMcapStorage, chunk_size=chunk_size)}
        self.chunk_size = chunk_size

    @property
    def mcap_path(self) -> Path:
        """The MCAP file of the bag."""
        return self.path / f"{self.path.name}.mcap"

    @property
    def chunks_written(self) -> int:
        """Chunks on disk so far."""
        storage = self.storage
        return storage.chunks_written if isinstance(storage, _ChunkedMcapStorage) else 0

    def pending_bytes(self) -> int:
        """Bytes of the chunk still in memory (what a kill now would lose)."""
        storage = self.storage
        return storage.chunk.bio.tell() if isinstance(storage, _ChunkedMcapStorage) else 0

    def close_chunk_if_older(self, max_age_s: float) -> bool:
        """Write the chunk in memory if it holds messages and is older than ``max_age_s``.

        Returns whether a chunk was written.
        """
        storage = self.storage
        if not isinstance(storage, _ChunkedMcapStorage) or not storage.chunk.msgs:
            return False
        if time.monotonic() - storage.chunk_opened < max_age_s:
            return False
        storage.close_chunk()
        return True


# ---------------------------------------------------------------------- reading back, recovery
@dataclass(frozen=True)
class McapChannel:
    """A channel (one topic and type) of an MCAP file, as the recorder wrote it."""

    channel_id: int
    topic: str
    msgtype: str
    msgdef: str
    offered_qos_profiles: tuple[Qos, ...]


@dataclass
class McapScan:
    """What :func:`scan_mcap` found: the channels, the messages, whether the file was whole."""

    channels: dict[int, McapChannel] = field(default_factory=dict)
    messages: list[tuple[int, int, bytes]] = field(default_factory=list)
    """(channel id, log time ns, CDR bytes) in file order."""
    complete: bool = False
    """True if the file ended with its footer (closed cleanly)."""
    error: str = ""
    """Why the reading stopped early (the truncated record), empty for a complete file."""

    def counts(self) -> dict[str, int]:
        """Messages per topic."""
        out = {channel.topic: 0 for channel in self.channels.values()}
        for channel_id, _, _ in self.messages:
            out[self.channels[channel_id].topic] += 1
        return out


def scan_mcap(path: Path | str) -> McapScan:
    """Read every complete record of an MCAP file, also one cut short by a kill.

    Parameters
    ----------
    path : path-like
        The ``.mcap`` file.

    Returns
    -------
    McapScan
        The channels and messages before the first incomplete record; ``complete`` says
        whether the file ended with its footer.
    """
    from mcap.exceptions import McapError
    from mcap.records import Channel, Footer, Message, Schema
    from mcap.stream_reader import StreamReader

    scan = McapScan()
    schemas: dict[int, Schema] = {}
    with open(path, "rb") as stream:
        reader = StreamReader(stream, record_size_limit=None)
        records: Iterator = iter(reader.records)
        while True:
            try:
                record = next(records)
            except StopIteration:
                break
            except (McapError, EOFError, ValueError, OSError) as error:
                scan.error = type(error).__name__ + (f": {error}" if str(error) else "")
                break
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                schema = schemas[record.schema_id]
                qos = record.metadata.get(QOS_METADATA_KEY, "")
                scan.channels[record.id] = McapChannel(
                    record.id, record.topic, schema.name, schema.data.decode(),
                    tuple(parse_qos(qos)) if qos else ())
            elif isinstance(record, Message):
                scan.messages.append((record.channel_id, record.log_time, bytes(record.data)))
            elif isinstance(record, Footer):
                scan.complete = True
    return scan


def recover_bag(source: Path | str, output: Path | str,
                typestore: Typestore | None = None) -> dict[str, int]:
    """Rewrite the MCAP file of a killed recording as a complete bag at ``output``.

    The complete chunks of ``source`` (a bag directory with one ``.mcap`` file, or the file)
    are copied, message by message and in order, into a new bag with ``metadata.yaml``. The
    offered QoS profiles and the message definitions come from the MCAP channels and schemas;
    the type hashes from rosbags' Jazzy typestore (the recorder records only its types).

    Returns
    -------
    dict
        Messages recovered per topic.

    Raises
    ------
    FileNotFoundError
        If ``source`` holds no ``.mcap`` file.
    rosbags.rosbag2.WriterError
        If ``output`` exists.
    """
    source = Path(source)
    files = [source] if source.is_file() else sorted(source.glob("*.mcap"))
    if len(files) != 1:
        raise FileNotFoundError(f"{source} holds {len(files)} .mcap files, expected one")
    scan = scan_mcap(files[0])
    store = typestore or jazzy_typestore()
    writer = ChunkedBagWriter(output)
    writer.open()
    try:  # closed also after an error: what was copied stays readable
        connections = {}
        for channel in scan.channels.values():
            connections[channel.channel_id] = writer.add_connection(
                channel.topic, channel.msgtype, msgdef=channel.msgdef,
                rihs01=store.hash_rihs01(channel.msgtype),
                offered_qos_profiles=list(channel.offered_qos_profiles))
        for channel_id, timestamp, data in scan.messages:
            writer.write(connections[channel_id], timestamp, data)
    finally:
        writer.close()
    return scan.counts()

