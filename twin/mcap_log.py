"""MCAP run logs: the writer every run uses and a reader for logs, whole or cut short.

The contract (topics, fields, metadata) is in docs/mcap.md. Message log times are simulated
time in nanoseconds, so the same seed gives the same messages.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.records import Channel, Message, Metadata
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from twin import schemas
from twin.errors import UserError

METADATA_RUN = "cranetwin"
METADATA_STATUS = "cranetwin.status"

TOPICS = {
    "/crane/state": schemas.CRANE_STATE,
    "/crane/command": schemas.CRANE_COMMAND,
    "/crane/reference": schemas.CRANE_REFERENCE,
    "/disturbance/wind": schemas.WIND,
    "/tf": schemas.FRAME_TRANSFORMS,
    "/scene": schemas.SCENE_UPDATE,
}

#: A chunk is closed and the file flushed after this much simulated time, or this much wall
#: time, whichever comes first: a killed run leaves all but the last half second readable.
FLUSH_SIM_SECONDS = 0.5
FLUSH_WALL_SECONDS = 1.0


def check_log_path(path: Path, overwrite: bool) -> None:
    """Refuse, before any work, a log path that :func:`open_for_writing` would refuse."""
    path = Path(path)
    if path.suffix != ".mcap":
        raise UserError(f"{path}: a log must end in .mcap; name it e.g. {path.with_suffix('.mcap')}")
    if path.is_dir():
        raise UserError(f"{path}: is a directory; give a file name ending in .mcap")
    if path.exists() and not overwrite:
        raise UserError(f"{path}: exists; pass --overwrite to replace it or choose another -o")


def open_for_writing(path: Path, overwrite: bool):
    """Open ``path`` for a new log; refuse an existing file unless ``overwrite``."""
    path = Path(path)
    check_log_path(path, overwrite)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        return open(path, "wb" if overwrite else "xb")
    except OSError as exc:
        raise UserError(f"{path}: cannot write ({exc.strerror}); choose a writable -o") from None


def _ns(t: float) -> int:
    return int(round(t * 1e9))


class RunLog:
    """Writer for one run. Use as a context manager; ``close(status)`` records how it ended."""

    def __init__(self, path: str | Path, overwrite: bool = False):
        self.path = Path(path)
        self._file = open_for_writing(self.path, overwrite)
        self._writer = Writer(self._file, compression=CompressionType.ZSTD, chunk_size=1 << 20)
        self._writer.start(profile="", library="cranetwin")
        self._channels: dict[str, int] = {}
        for topic, schema in TOPICS.items():
            self.add_topic(topic, schema)
        self._sequence = 0
        self._last_flush_sim = 0.0
        self._last_flush_wall = time.monotonic()
        self._closed = False
        self.messages = 0

    def add_topic(self, topic: str, schema: dict[str, Any]) -> None:
        """Register a JSON channel; ``schema`` is a JSON schema with a ``title``."""
        if topic in self._channels:
            raise ValueError(f"topic {topic} is registered twice")
        sid = self._writer.register_schema(
            name=schema["title"], encoding="jsonschema", data=schemas.encoded(schema)
        )
        self._channels[topic] = self._writer.register_channel(
            topic=topic, message_encoding="json", schema_id=sid
        )

    def write(self, topic: str, t: float, payload: dict[str, Any]) -> None:
        """Log a JSON-serialisable payload at simulated time ``t`` [s]."""
        self.write_encoded(topic, t, json.dumps(payload, separators=(",", ":")).encode())

    def write_encoded(self, topic: str, t: float, data: bytes) -> None:
        """Log an already JSON-encoded message (the per-step hot path)."""
        ns = _ns(t)
        self._sequence += 1
        self._writer.add_message(
            channel_id=self._channels[topic],
            log_time=ns,
            publish_time=ns,
            sequence=self._sequence,
            data=data,
        )
        self.messages += 1
        if t - self._last_flush_sim >= FLUSH_SIM_SECONDS:
            self.flush(t)

    def flush(self, t: float | None = None) -> None:
        now = time.monotonic()
        self._writer.flush()
        self._file.flush()
        self._last_flush_wall = now
        if t is not None:
            self._last_flush_sim = t

    def maybe_flush_wall(self, t: float) -> None:
        """Flush when a wall-clock second has passed (slow runs, e.g. while rendering)."""
        if time.monotonic() - self._last_flush_wall >= FLUSH_WALL_SECONDS:
            self.flush(t)

    def metadata(self, name: str, data: dict[str, Any]) -> None:
        """A metadata record; each value is stored as its JSON text."""
        self._writer.add_metadata(name, {k: json.dumps(v) for k, v in data.items()})
        self._file.flush()

    def close(self, status: str = "complete", **details: Any) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            self.metadata(METADATA_STATUS, {"status": status, **details})
            self._writer.finish()
        finally:
            self._file.close()

    def __enter__(self) -> "RunLog":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close("complete")
        elif issubclass(exc_type, KeyboardInterrupt):
            self.close("interrupted", message="stopped by the user")
        else:
            self.close("error", message=str(exc) or exc_type.__name__)


class FlatEncoder:
    """JSON for a flat message of numbers with fixed keys, ~3x faster than ``json.dumps``.

    Python's float repr is valid JSON for finite values; a NaN or inf falls back to json.dumps
    (which writes ``NaN``), so a diverging state is still logged as it was.
    """

    def __init__(self, fields: list[str]):
        self.fields = fields
        self._template = "{" + ",".join(f'"{name}":%r' for name in fields) + "}"

    def __call__(self, values: list[float]) -> bytes:
        if math.isfinite(sum(values)):  # NaN and inf survive a sum; one test, not n
            return (self._template % tuple(values)).encode()
        return json.dumps(dict(zip(self.fields, values)), separators=(",", ":")).encode()


@dataclass
class LogContents:
    """What a reader gets back: messages per topic, metadata by name, and whether it was cut."""

    path: Path
    messages: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    metadata: dict[str, dict[str, Any]] = field(default_factory=dict)
    truncated: bool = False

    @property
    def run(self) -> dict[str, Any]:
        return self.metadata.get(METADATA_RUN, {})

    @property
    def status(self) -> str:
        """complete, diverged, error, interrupted, or 'unfinished' for a killed run."""
        return self.metadata.get(METADATA_STATUS, {}).get("status", "unfinished")

    def topic(self, name: str) -> list[dict[str, Any]]:
        return self.messages.get(name, [])


def read_log(path: str | Path, topics: set[str] | None = None) -> LogContents:
    """Read a cranetwin MCAP log, keeping everything before any truncation.

    Raises :class:`UserError` when the file is missing or is not MCAP at all.
    """
    path = Path(path)
    out = LogContents(path)
    if not path.is_file():
        raise UserError(f"{path}: no such log file")
    channels: dict[int, str] = {}
    with open(path, "rb") as stream:
        if stream.read(8) != b"\x89MCAP0\r\n":
            raise UserError(f"{path}: not an MCAP file (bad magic); pass a log written by cranetwin")
        stream.seek(0)
        try:
            for rec in StreamReader(stream, validate_crcs=True).records:
                if isinstance(rec, Channel):
                    channels[rec.id] = rec.topic
                elif isinstance(rec, Message):
                    topic = channels.get(rec.channel_id)
                    if topic is not None and (topics is None or topic in topics):
                        out.messages.setdefault(topic, []).append(json.loads(rec.data))
                elif isinstance(rec, Metadata):
                    out.metadata[rec.name] = {k: json.loads(v) for k, v in rec.metadata.items()}
        except (McapError, EOFError, ValueError, OSError, KeyError) as exc:
            # A killed writer leaves a partial chunk or no footer: keep what came before.
            out.truncated = True
            out.metadata.setdefault("cranetwin.read_error", {"error": f"{type(exc).__name__}: {exc}"})
    if METADATA_RUN not in out.metadata and not out.messages:
        raise UserError(f"{path}: holds no cranetwin run (no '{METADATA_RUN}' metadata, no messages)")
    return out
