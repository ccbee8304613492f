"""A run's trajectory as a file, written in chunks while the run goes: Parquet or CSV.

One row per robot and sample, in sample order and then robot order; the columns are
:data:`COLUMNS`: the sample's number and time, the robot, its species, the steered point
(``x``, ``y``: the robot, or a unicycle's look-ahead point), the input applied (``ux``, ``uy``)
and the coverage controller's nominal input, the smallest barrier value ``h``, the safety
filter's flags, for unicycles the heading ``theta`` (rad), and for a run with a ``schedule``
each robot's ``status`` (``pending``, ``active`` or ``failed``: a robot that joins later is at
its join position until then, a failed one where it stopped). A geographic site's run (a
scenario with ``geo``, whose ``lonlat`` is on) adds :data:`LONLAT_COLUMNS` last: the steered
point's longitude and latitude (deg, WGS 84), for QGIS or a web map; its Parquet metadata
holds the frame (``terracover_frame``, the JSON of
:meth:`~terracover.geo.frame.GeoFrame.metadata`). The inputs and flags of the
last sample (none is applied) are null, as is ``h`` where it is not finite (no barrier). The
first eleven columns are those of the ``trajectory.csv`` of earlier versions, in the same order.

:class:`TrajectoryWriter` is a :class:`~terracover.simulate.Recorder`: it buffers
``chunk_rows`` rows and hands each chunk to pyarrow's writer (a Parquet row group, or a block
of CSV lines), so its memory is flat in the number of steps. The file is the same whatever the
chunk size. The chunks are encoded and written on a thread of their own, one after another,
while the run computes the next: pyarrow's writers release the interpreter's lock, so on a
second core the writing costs the run little more than copying each sample into the buffers.
At most two chunks are held (the one being written and the one filling); a chunk's write
error is raised at the next chunk or at the end. Parquet (the default of ``terracover run``)
is columnar, compressed (snappy) and typed: pandas, polars, DuckDB, R's arrow and
:func:`read_trajectory` read it. CSV holds the same columns as text (floats in their shortest
exact form, nulls as empty fields, flags ``true``/``false``).

Examples
--------
>>> import tempfile, pathlib, numpy as np, terracover as tc
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> writer = TrajectoryWriter(folder / "trajectory.parquet")
>>> result = tc.simulate_to(tc.load_scenario("paper-exp2"), [writer], steps=3)
>>> back = read_trajectory(folder / "trajectory.parquet")
>>> np.array_equal(back["positions"], result.positions), back["u"].shape
(True, (3, 10, 2))
"""

from __future__ import annotations

import contextlib
import json
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from terracover import __version__
from terracover.errors import ArgumentError, OutputError
from terracover.simulate import Recorder, RunEnd, RunInfo, Sample

if TYPE_CHECKING:
    from terracover.geo.frame import GeoFrame

__all__ = [
    "COLUMNS",
    "DEFAULT_FORMAT",
    "FLAG_COLUMNS",
    "FORMATS",
    "LONLAT_COLUMNS",
    "TrajectoryWriter",
    "read_trajectory",
    "trajectory_file",
]

#: The formats :class:`TrajectoryWriter` writes, by their file suffix.
FORMATS = ("parquet", "csv")
#: The format of ``terracover run`` unless ``--trajectory`` says otherwise.
DEFAULT_FORMAT = "parquet"
#: The first columns, those of every trajectory file (and of earlier versions' CSV).
BASE_COLUMNS = (
    "step",
    "t",
    "robot",
    "species",
    "x",
    "y",
    "ux",
    "uy",
    "ux_nominal",
    "uy_nominal",
    "h",
)
#: The safety filter's flags per robot and step (``Result.intervened`` and so on).
FLAG_COLUMNS = ("intervened", "fallback", "corrected", "speed_limited", "barrier_active")
#: Every column; unicycles' files add ``theta`` after these.
COLUMNS = (*BASE_COLUMNS, *FLAG_COLUMNS)
#: The columns a geographic site's files add last: the steered point in WGS 84 (deg).
LONLAT_COLUMNS = ("lon", "lat")
#: Rows buffered before a chunk is written (about 6 MB of buffers; a Parquet row group). Small
#: enough that a short run's chunks are written while it goes, on the writer thread.
CHUNK_ROWS = 65_536
_FLOATS = ("t", "x", "y", "ux", "uy", "ux_nominal", "uy_nominal", "h", "theta", "lon", "lat")
_UNSAFE_CSV = (",", '"', "\n", "\r")


def trajectory_file(fmt: str) -> str:
    """The file name of a run folder's trajectory in ``fmt`` (``trajectory.parquet``...)."""
    if fmt not in FORMATS:
        raise ArgumentError(f"trajectory format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    return f"trajectory.{fmt}"


def _schema(unicycle: bool, frame: GeoFrame | None = None, status: bool = False) -> Any:
    import pyarrow as pa

    fields = [
        pa.field("step", pa.int32(), nullable=False),
        pa.field("t", pa.float64(), nullable=False),
        pa.field("robot", pa.int32(), nullable=False),
        pa.field("species", pa.dictionary(pa.int32(), pa.string()), nullable=False),
        pa.field("x", pa.float64(), nullable=False),
        pa.field("y", pa.float64(), nullable=False),
        *(pa.field(c, pa.float64()) for c in ("ux", "uy", "ux_nominal", "uy_nominal", "h")),
        *(pa.field(c, pa.bool_()) for c in FLAG_COLUMNS),
    ]
    if unicycle:
        fields.append(pa.field("theta", pa.float64(), nullable=False))
    if status:
        fields.append(pa.field("status", pa.dictionary(pa.int8(), pa.string()), nullable=False))
    metadata = {"terracover_version": __version__}
    if frame is not None:
        metadata["terracover_frame"] = json.dumps(frame.metadata())
        if frame.lonlat:
            fields.extend(pa.field(c, pa.float64(), nullable=False) for c in LONLAT_COLUMNS)
    return pa.schema(fields, metadata=metadata)


class TrajectoryWriter(Recorder):
    """Streams a run's trajectory to ``path`` in chunks of ``chunk_rows`` rows.

    ``fmt`` is ``parquet`` or ``csv`` (default: from the suffix of ``path``). Pass it to
    :func:`terracover.simulate_to` as one of its ``recorders``, or replay a finished
    :class:`~terracover.simulate.Result` into it (:func:`terracover.simulate.replay`).

    Raises
    ------
    ArgumentError
        An unknown format or a chunk size that is not a positive integer.
    OutputError
        The file cannot be written (raised by the run).
    """

    def __init__(self, path: str | Path, fmt: str | None = None, *, chunk_rows: int = CHUNK_ROWS):
        if not isinstance(path, str | Path):
            raise ArgumentError(f"path must be a str or Path, got {path!r}")
        self.path = Path(path)
        fmt = fmt if fmt is not None else self.path.suffix.lstrip(".").lower()
        if fmt not in FORMATS:
            raise ArgumentError(
                f"{self.path}: a trajectory is written as {' or '.join(FORMATS)}, got {fmt!r}"
            )
        if isinstance(chunk_rows, bool) or not isinstance(chunk_rows, int) or chunk_rows < 1:
            raise ArgumentError(f"chunk_rows must be a positive integer, got {chunk_rows!r}")
        self.fmt = fmt
        self.chunk_rows = chunk_rows
        self._writer: Any = None
        self._file: Any = None
        self._pool: ThreadPoolExecutor | None = None
        self._pending: Future[None] | None = None

    def begin(self, run: RunInfo) -> None:
        import pyarrow as pa

        self._n = n = run.n
        self._unicycle = run.unicycle
        frame = run.world.frame
        self._frame = frame if frame is not None and frame.lonlat else None
        self._chunk = max(1, self.chunk_rows // max(n, 1))  # samples a chunk
        self._status = run.status
        self._schema = _schema(run.unicycle, frame, run.status)
        names = list(dict.fromkeys(run.species))
        self._dictionary = pa.array(names, pa.string())
        code = {s: i for i, s in enumerate(names)}
        self._species = np.array([code[s] for s in run.species], dtype=np.int32)
        self._robot = np.arange(n, dtype=np.int32)
        self._csv_quoting = "needed" if any(c in s for s in names for c in _UNSAFE_CSV) else "none"
        self._new_buffers()
        self._open()
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="terracover-trajectory")

    def _new_buffers(self) -> None:
        k, n = self._chunk, self._n
        self._count = 0
        self._step = np.empty(k, dtype=np.int32)
        self._time = np.empty(k)
        self._applied = np.empty(k, dtype=bool)
        self._float = {
            c: np.empty((k, n))
            for c in ("x", "y", "ux", "uy", "ux_nominal", "uy_nominal", "h")
            + (("theta",) if self._unicycle else ())
        }
        self._flag = {c: np.empty((k, n), dtype=bool) for c in FLAG_COLUMNS}
        self._codes = np.empty((k, n), dtype=np.int8)

    def _open(self) -> None:
        try:
            if self.fmt == "parquet":
                import pyarrow.parquet as pq

                self._writer = pq.ParquetWriter(
                    self.path, self._schema, compression="snappy", use_dictionary=["species"]
                )
            else:
                import pyarrow.csv as pcsv

                header = list(self._schema.names)
                self._file = open(self.path, "wb")  # noqa: SIM115 - closed in close()
                self._file.write((",".join(header) + "\n").encode("utf-8"))
                options = pcsv.WriteOptions(include_header=False, quoting_style=self._csv_quoting)
                self._writer = pcsv.CSVWriter(self._file, self._schema, write_options=options)
        except OSError as exc:
            self.close()
            raise OutputError(f"{self.path}: cannot write: {exc.strerror or exc}") from None

    def record(self, sample: Sample) -> None:
        j = self._count
        self._step[j] = sample.index
        self._time[j] = sample.time
        f = self._float
        f["x"][j] = sample.positions[:, 0]
        f["y"][j] = sample.positions[:, 1]
        f["h"][j] = sample.h
        if self._unicycle and sample.poses is not None:
            f["theta"][j] = sample.poses[:, 2]
        if sample.status is not None:
            self._codes[j] = sample.status
        applied = sample.u is not None
        self._applied[j] = applied
        if applied:
            assert sample.u is not None and sample.nominal is not None
            f["ux"][j] = sample.u[:, 0]
            f["uy"][j] = sample.u[:, 1]
            f["ux_nominal"][j] = sample.nominal[:, 0]
            f["uy_nominal"][j] = sample.nominal[:, 1]
            for c in FLAG_COLUMNS:
                self._flag[c][j] = getattr(sample, c)
        self._count += 1
        if self._count == self._chunk or sample.last:  # the last: written while others end
            self._flush()

    def _flush(self) -> None:
        """Hand the buffered samples to the writer thread (after the chunk before them)."""
        m = self._count
        if m == 0:
            return
        lonlat = None
        if self._frame is not None:  # pyproj on the run's thread: its transformer stays here
            xy = np.column_stack([self._float["x"][:m].ravel(), self._float["y"][:m].ravel()])
            lonlat = self._frame.to_lonlat(xy)
        chunk = _Chunk(
            self._step[:m],
            self._time[:m],
            self._applied[:m],
            {c: buf[:m] for c, buf in self._float.items()},
            {c: buf[:m] for c, buf in self._flag.items()},
            self._codes[:m],
            lonlat,
        )
        self._new_buffers()  # the chunk's arrays are the thread's now
        self._wait()
        assert self._pool is not None
        self._pending = self._pool.submit(self._write, chunk)

    def _wait(self) -> None:
        """Wait for the chunk being written; its error, if any, is raised here."""
        pending, self._pending = self._pending, None
        if pending is not None:
            pending.result()

    def _write(self, chunk: _Chunk) -> None:
        """One chunk as a table, to the file (on the writer thread)."""
        import pyarrow as pa

        n = self._n
        m = len(chunk.step)
        rows = m * n
        idle = np.repeat(~chunk.applied, n)  # the last sample: no input applied
        cols: dict[str, Any] = {
            "step": pa.array(np.repeat(chunk.step, n)),
            "t": pa.array(np.repeat(chunk.time, n)),
            "robot": pa.array(np.tile(self._robot, m)),
            "species": pa.DictionaryArray.from_arrays(
                pa.array(np.tile(self._species, m)), self._dictionary
            ),
        }
        for c, buf in chunk.floats.items():
            values = buf.reshape(rows)
            if c in ("ux", "uy", "ux_nominal", "uy_nominal"):
                cols[c] = pa.array(values, mask=idle if idle.any() else None)
            elif c == "h":
                bad = ~np.isfinite(values)
                cols[c] = pa.array(values, mask=bad if bad.any() else None)
            else:
                cols[c] = pa.array(values)
        if chunk.lonlat is not None:
            cols["lon"], cols["lat"] = pa.array(chunk.lonlat[:, 0]), pa.array(chunk.lonlat[:, 1])
        for c, flag in chunk.flags.items():
            cols[c] = pa.array(flag.reshape(rows), mask=idle if idle.any() else None)
        if self._status:
            from terracover.mission.run import STATUS

            cols["status"] = pa.DictionaryArray.from_arrays(
                pa.array(chunk.codes.reshape(rows)), pa.array(STATUS, pa.string())
            )
        table = pa.table({name: cols[name] for name in self._schema.names}, schema=self._schema)
        try:
            self._writer.write_table(table)
        except OSError as exc:
            raise OutputError(f"{self.path}: cannot write: {exc.strerror or exc}") from None

    def end(self, run: RunEnd) -> None:
        self._flush()
        self._wait()
        self._stop()
        writer, self._writer = self._writer, None
        try:
            if writer is not None:
                writer.close()
            if self._file is not None:
                self._file.close()
                self._file = None
        except OSError as exc:
            raise OutputError(f"{self.path}: cannot write: {exc.strerror or exc}") from None

    def _stop(self) -> None:
        pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(wait=True)

    def close(self) -> None:
        """Release the file (a run that failed leaves it incomplete: its folder is dropped)."""
        with contextlib.suppress(Exception):  # the run's own error is the one to report
            self._wait()
        self._stop()
        writer, self._writer = self._writer, None
        file, self._file = self._file, None
        for thing in (writer, file):
            if thing is not None:
                with contextlib.suppress(Exception):  # the run's own error is the one to report
                    thing.close()


@dataclass(frozen=True, eq=False)
class _Chunk:
    """Samples buffered for one write: per sample, then ``(samples, n)`` per robot."""

    step: NDArray[np.int32]
    time: NDArray[np.float64]
    applied: NDArray[np.bool_]
    floats: dict[str, NDArray[np.float64]]
    flags: dict[str, NDArray[np.bool_]]
    codes: NDArray[np.int8]
    lonlat: NDArray[np.float64] | None


def read_trajectory(path: str | Path) -> dict[str, Any]:
    """A trajectory file (Parquet or CSV, by its suffix) as arrays shaped like a Result's.

    Returns a dict: ``samples`` (S,) sample numbers, ``times`` (S,), ``species`` (a tuple, per
    robot), ``positions`` (S, n, 2), ``h`` (S, n) (NaN where not finite), ``u`` and
    ``nominal`` (S-1, n, 2), each flag of :data:`FLAG_COLUMNS` (S-1, n), for unicycles
    ``theta`` (S, n), for a run with a schedule ``status`` (S, n) codes of
    :data:`terracover.mission.run.STATUS`, and for a geographic site's runs ``lonlat``
    (S, n, 2) degrees.

    Raises
    ------
    OutputError
        The file cannot be read, or is not a trajectory.
    """
    import pyarrow as pa

    path = Path(path)
    try:
        if path.suffix.lower() == ".parquet":
            import pyarrow.parquet as pq

            table = pq.read_table(path)
        else:
            import pyarrow.csv as pcsv

            types = {c: pa.float64() for c in _FLOATS}
            types |= {"step": pa.int64(), "robot": pa.int64(), "species": pa.string()}
            types |= {c: pa.bool_() for c in FLAG_COLUMNS} | {"status": pa.string()}
            table = pcsv.read_csv(path, convert_options=pcsv.ConvertOptions(column_types=types))
    except (OSError, pa.ArrowInvalid) as exc:
        raise OutputError(f"{path}: cannot read the trajectory: {exc}") from None
    missing = [c for c in BASE_COLUMNS if c not in table.column_names]
    if missing:
        raise OutputError(f"{path}: not a trajectory: no column {', '.join(missing)}")

    def column(name: str, dtype: Any = float) -> NDArray[Any]:
        col = table.column(name)
        if dtype is float:
            return np.asarray(col.to_numpy(zero_copy_only=False), dtype=float)
        if dtype is bool:
            return np.asarray(col.fill_null(False).to_numpy(zero_copy_only=False), dtype=bool)
        return np.asarray(col.to_numpy(zero_copy_only=False))

    robot = column("robot", int).astype(np.intp)
    n = int(robot.max()) + 1 if len(robot) else 0
    samples_n = len(robot) // n if n else 0
    if n and (len(robot) != samples_n * n or not np.array_equal(robot[:n], np.arange(n))):
        raise OutputError(f"{path}: not a trajectory: rows are not robot by robot per sample")

    def grid(name: str, dtype: Any = float) -> NDArray[Any]:
        return column(name, dtype).reshape(samples_n, n)

    step = grid("step", int)
    out: dict[str, Any] = {
        "samples": step[:, 0].astype(np.intp) if n else np.zeros(0, dtype=np.intp),
        "times": grid("t")[:, 0] if n else np.zeros(0),
        "species": tuple(str(s) for s in grid("species", str)[0]) if n else (),
        "positions": np.stack([grid("x"), grid("y")], axis=-1),
        "h": grid("h"),
        "u": np.stack([grid("ux"), grid("uy")], axis=-1)[:-1],
        "nominal": np.stack([grid("ux_nominal"), grid("uy_nominal")], axis=-1)[:-1],
    }
    for c in FLAG_COLUMNS:
        if c in table.column_names:
            out[c] = grid(c, bool)[:-1]
    if "theta" in table.column_names:
        out["theta"] = grid("theta")
    if all(c in table.column_names for c in LONLAT_COLUMNS):
        out["lonlat"] = np.stack([grid("lon"), grid("lat")], axis=-1)
    if "status" in table.column_names:
        from terracover.mission.run import STATUS

        names = grid("status", str)
        out["status"] = np.array([[STATUS.index(str(s)) for s in row] for row in names], np.int8)
    return out
