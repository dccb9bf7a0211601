"""logger=tensorboard: one event file in `<job>/tensorboard/`, made of TensorBoard's own protos.

Only the `tensorboard` package is needed (no TensorFlow, no PyTorch): its summary protos
hold the scalars, its HParams plugin's `hparams_pb` the config (the HParams tab then
compares the jobs of a sweep), and each figure is an image summary of the PNG as drawn.
`tensorboard --logdir <sweep dir>` shows every job as the run `<n>/tensorboard`. A rerun of
the job replaces its event file.

The file is framed here (TFRecord: length, masked CRC-32C of the length, the event, its
masked CRC-32C) and written atomically, instead of through TensorBoard's EventFileWriter,
whose pure-Python CRC-32C takes about 1.7 s per MB; google-crc32c (in the extra) does it in
C, and TensorBoard's own function is the fallback.
"""
from __future__ import annotations

import io
import os
import socket
import struct
import time
from dataclasses import dataclass

from ..atomic import atomic_write_bytes
from .registry import backend


@dataclass
class TensorboardOptions:
    """conf/logger/tensorboard.yaml."""

    every: int = 1  # log the mean of each block of `every` episodes (1: every episode)
    per_seed: bool = True  # also each seed's series (jobs of several seeds)
    figures: bool = True  # the run's figures as images


def _png_size(data: bytes) -> tuple[int, int]:
    """(width, height) from a PNG's IHDR chunk."""
    return struct.unpack(">II", data[16:24])


def _masked_crc():
    """TFRecord's masked CRC-32C: google-crc32c's C code when installed."""
    try:
        import google_crc32c
    except ImportError:
        from tensorboard.compat.tensorflow_stub.pywrap_tensorflow import masked_crc32c

        return masked_crc32c

    def masked(data: bytes) -> int:
        crc = google_crc32c.value(data)
        return (((crc >> 15) | (crc << 17)) + 0xA282EAD8) & 0xFFFFFFFF
    return masked


def tfrecords(events) -> bytes:
    """Serialized events framed as TFRecords, the format of an event file."""
    crc = _masked_crc()
    buf = io.BytesIO()
    for ev in events:
        data = ev.SerializeToString()
        head = struct.pack("<Q", len(data))
        buf.write(head + struct.pack("<I", crc(head)) + data + struct.pack("<I", crc(data)))
    return buf.getvalue()


@backend("tensorboard", TensorboardOptions, requires=("tensorboard",), extra="tensorboard")
def write_tensorboard(rec, opts: TensorboardOptions) -> str:
    """Write the job's hparams, step metrics, final metrics and figures as one event file."""
    from tensorboard.compat.proto.event_pb2 import Event
    from tensorboard.compat.proto.summary_pb2 import Summary
    from tensorboard.plugins.hparams import summary_v2 as hparams

    logdir = rec.context.job_dir / "tensorboard"
    for old in logdir.glob("events.out.tfevents.*"):
        old.unlink()
    now = time.time()
    by_step: dict[int, list] = {}
    for s in rec.series(opts.every, opts.per_seed):
        for step, v in zip(s.steps.tolist(), s.values.tolist()):
            by_step.setdefault(step, []).append(Summary.Value(tag=s.name, simple_value=v))
    last = rec.episodes
    by_step.setdefault(last, []).extend(
        Summary.Value(tag=k, simple_value=v) for k, v in rec.finals(opts.per_seed).items())
    if opts.figures:
        for p in rec.figures:
            png = p.read_bytes()
            w, h = _png_size(png)
            by_step[last].append(Summary.Value(tag=f"figures/{p.stem}", image=Summary.Image(
                height=h, width=w, colorspace=4, encoded_image_string=png)))
    events = [Event(wall_time=now, file_version="brain.Event:2"),
              Event(wall_time=now, step=0, summary=hparams.hparams_pb(
                  rec.params(), trial_id=rec.context.run_name, start_time_secs=now))]
    events += [Event(wall_time=now, step=step, summary=Summary(value=by_step[step]))
               for step in sorted(by_step)]
    name = f"events.out.tfevents.{int(now)}.{socket.gethostname()}.{os.getpid()}.apf"
    atomic_write_bytes(logdir / name, tfrecords(events), sync=False)
    return str(logdir)
