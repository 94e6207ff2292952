"""File helpers: atomic writes, YAML, CSV and the calibkit pose table.

Pose CSV (see ``../shared/CONVENTIONS.md``), one row per pose, header required,
optional ``id`` column (joins rows of different files; otherwise row order does):

* quaternion form: ``x_m,y_m,z_m,qx,qy,qz,qw`` (quaternion ``[x, y, z, w]``).
  ``x_mm,y_mm,z_mm`` is read as millimetres. Unlabelled ``x,y,z`` need an explicit unit.
* matrix form: ``m00 … m33``, the 4x4 row-major; translation in metres unless an
  explicit unit is given.
* Euler form: ``x_m,y_m,z_m,euler_ZYX_1_deg,euler_ZYX_2_deg,euler_ZYX_3_deg`` —
  the sequence (scipy meaning: upper case intrinsic, lower case extrinsic) and
  the angle unit are part of the column names, so the file describes itself.

Every rotation read is validated (:func:`calibkit.geometry.check_rotation`,
:func:`~calibkit.geometry.check_quaternion_xyzw`); every NaN or non-numeric cell
is an :class:`~calibkit.errors.InputError` naming the file, line and column.
"""

from __future__ import annotations

import csv
import datetime as _dt
import hashlib
import io as _io
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from calibkit.errors import InputError
from calibkit.paths import (  # safe reading and atomic writing live in paths
    OutputSet,
    atomic_dir,
    atomic_outputs,
    atomic_path,
    atomic_write,
    read_text,
)

__all__ = [
    "FORMULA_START",
    "OutputSet",
    "PoseTable",
    "PositionTable",
    "atomic_dir",
    "atomic_outputs",
    "atomic_path",
    "atomic_write",
    "csv_cell",
    "csv_text",
    "csv_uncell",
    "file_sha256",
    "frame_csv",
    "provenance",
    "provenance_line",
    "read_csv_table",
    "read_poses_csv",
    "read_positions_csv",
    "read_yaml",
    "to_builtin",
    "write_poses_csv",
    "write_yaml",
]

LENGTH_UNITS_M = {"m": 1.0, "mm": 1e-3, "cm": 1e-2}


def file_sha256(path: str | os.PathLike[str]) -> str:
    """Hex SHA-256 of a file's bytes (recorded in outputs as provenance)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def provenance(
    inputs: Sequence[str | os.PathLike[str]] = (), *, command: str | None = None
) -> dict[str, Any]:
    """How an output was made: calibkit version, UTC time, the command (given by the
    caller: the CLI passes its command line; library calls leave it empty) and the
    SHA-256 of every input file."""
    from calibkit import __version__

    info: dict[str, Any] = {
        "calibkit_version": __version__,
        "created_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "command": command,
    }
    files = {}
    for p in inputs:
        if Path(p).is_file():
            files[str(p)] = file_sha256(p)
    if files:
        info["inputs_sha256"] = files
    return info


def provenance_line(prov: Mapping[str, Any]) -> str:
    """A :func:`provenance` mapping as one line of text (for comments)."""
    parts = [
        f"written by calibkit {prov.get('calibkit_version', '')}",
        str(prov.get("created_utc", "")),
    ]
    if prov.get("command"):
        parts.append(f"command: {prov['command']}")
    parts += [f"{k} sha256 {v}" for k, v in (prov.get("inputs_sha256") or {}).items()]
    return "; ".join(" ".join(p.split()) for p in parts if p)


# --------------------------------------------------------------------------- YAML


def to_builtin(obj: Any) -> Any:
    """Recursively turn numpy scalars/arrays, tuples, Paths, DataFrames (``{"columns": [...],
    "rows": [...]}``) and objects with a ``to_dict()`` (calibkit's records and models)
    into YAML/JSON-safe builtins."""
    t = type(obj)
    if t.__name__ == "DataFrame" and t.__module__.startswith("pandas"):
        return {
            "columns": [str(c) for c in obj.columns],
            "rows": [[to_builtin(v) for v in row] for row in obj.itertuples(index=False)],
        }
    if hasattr(obj, "to_dict") and not isinstance(obj, type) and not isinstance(obj, Mapping):
        return to_builtin(obj.to_dict())
    if isinstance(obj, Mapping):
        return {str(k): to_builtin(v) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return to_builtin(obj.tolist())
    if isinstance(obj, (list, tuple)):
        return [to_builtin(v) for v in obj]
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        return float(obj)
    if isinstance(obj, Path):
        return str(obj)
    return obj


def _yaml_error_line(exc: Exception) -> str:
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    if mark is not None:
        return f"line {mark.line + 1}, column {mark.column + 1}: {problem}"
    return str(problem)


def read_yaml(path: str | os.PathLike[str]) -> Any:
    """Parse a YAML file (safe loader). OpenCV FileStorage headers (``%YAML:1.0``,
    ``!!opencv-matrix``) are accepted. Errors name the file and the line."""

    p = Path(path)
    return parse_yaml_text(read_text(p, what="YAML file", max_bytes=MAX_YAML_BYTES), source=str(p))


#: Largest YAML file read (64 MiB) and most nodes its aliases may expand to (a "billion
#: laughs" file of 1 KB expands to 1e9 numbers): the document, expanded, holds at most
#: this many nodes more than it has written out.
MAX_YAML_BYTES = 64 * 2**20
MAX_YAML_ALIAS_NODES = 1_000_000


def _check_aliases(root: Any, source: str) -> None:
    """Refuse a composed YAML document whose aliases expand it beyond
    :data:`MAX_YAML_ALIAS_NODES` extra nodes (or make it recursive); linear in its size."""
    import yaml

    sizes: dict[int, int] = {}
    written = 0
    stack: list[tuple[Any, bool]] = [(root, False)]
    visiting: set[int] = set()
    while stack:
        node, done = stack.pop()
        key = id(node)
        if done:
            visiting.discard(key)
            kids = _yaml_children(node)
            sizes[key] = 1 + sum(sizes[id(k)] for k in kids)
            continue
        if key in sizes:
            continue
        if key in visiting:
            raise InputError(f"{source}: recursive YAML alias (a node that contains itself)")
        written += 1
        visiting.add(key)
        stack.append((node, True))
        for k in _yaml_children(node):
            if id(k) not in sizes:
                stack.append((k, False))
        if not isinstance(node, (yaml.SequenceNode, yaml.MappingNode, yaml.ScalarNode)):
            raise InputError(f"{source}: unexpected YAML node {type(node).__name__}")
    expanded = sizes[id(root)]
    if expanded - written > MAX_YAML_ALIAS_NODES:
        raise InputError(
            f"{source}: YAML aliases expand {written} nodes to {expanded:.3g} (an alias bomb?); "
            f"at most {MAX_YAML_ALIAS_NODES:.0e} more nodes are allowed"
        )


def _yaml_children(node: Any) -> list[Any]:
    import yaml

    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    if isinstance(node, yaml.MappingNode):
        return [n for kv in node.value for n in kv]
    return []


class _CalibkitLoader:
    """Namespace for the YAML loader class (built lazily so ``import calibkit.io`` stays light)."""

    loader: Any = None

    @classmethod
    def get(cls) -> Any:
        if cls.loader is None:
            import yaml

            class Loader(yaml.SafeLoader):
                def compose_document(self) -> Any:
                    node = super().compose_document()
                    if node is not None:
                        _check_aliases(node, getattr(self, "calibkit_source", "<yaml>"))
                    return node

            def _opencv_matrix(loader: Any, node: Any) -> Any:
                m = loader.construct_mapping(node, deep=True)
                data = np.asarray(m.get("data", []), dtype=float)
                rows, cols = int(m.get("rows", 0)), int(m.get("cols", 0))
                if data.size != rows * cols:
                    raise InputError(
                        f"opencv-matrix with rows={rows}, cols={cols} has {data.size} values"
                    )
                return {"rows": rows, "cols": cols, "data": data.tolist()}

            Loader.add_constructor("tag:yaml.org,2002:opencv-matrix", _opencv_matrix)
            cls.loader = Loader
        return cls.loader


def parse_yaml_text(text: str, *, source: str = "<text>") -> Any:
    """Parse YAML text; see :func:`read_yaml`."""
    import yaml

    if text.startswith("%YAML:1.0") or text.startswith("%YAML 1.0"):
        # OpenCV FileStorage writes a YAML 1.0 directive that PyYAML rejects.
        text = text.split("\n", 1)[1] if "\n" in text else ""
    try:
        loader = _CalibkitLoader.get()(text)  # the reader refuses control characters here
    except yaml.YAMLError as exc:
        raise InputError(f"{source}: malformed YAML: {_yaml_error_line(exc)}") from None
    loader.calibkit_source = source
    try:
        return loader.get_single_data()
    except InputError as exc:
        msg = str(exc)
        raise InputError(msg if msg.startswith(source) else f"{source}: {msg}") from None
    except yaml.YAMLError as exc:
        raise InputError(f"{source}: malformed YAML: {_yaml_error_line(exc)}") from None
    except RecursionError:
        raise InputError(f"{source}: YAML nested too deeply to read") from None
    finally:
        loader.dispose()


def write_yaml(path: str | os.PathLike[str], data: Mapping[str, Any]) -> None:
    """Write a mapping as block YAML, atomically; numeric lists stay on one line."""
    with atomic_write(path) as fh:
        fh.write(dump_yaml(data))


def dump_yaml(data: Mapping[str, Any]) -> str:
    """YAML text of a mapping: key order kept, flat numeric lists in flow style."""
    import yaml

    class Dumper(yaml.SafeDumper):
        pass

    def _list(dumper: Any, value: list[Any]) -> Any:
        flow = all(isinstance(v, (int, float, str, bool)) or v is None for v in value)
        return dumper.represent_sequence("tag:yaml.org,2002:seq", value, flow_style=flow)

    def _float(dumper: Any, value: float) -> Any:
        text = repr(float(value))
        if text in ("nan", "inf", "-inf"):
            text = {"nan": ".nan", "inf": ".inf", "-inf": "-.inf"}[text]
        return dumper.represent_scalar("tag:yaml.org,2002:float", text)

    Dumper.add_representer(list, _list)
    Dumper.add_representer(float, _float)
    return yaml.dump(
        to_builtin(data), Dumper=Dumper, sort_keys=False, allow_unicode=True, width=100
    )


# --------------------------------------------------------------------------- CSV

#: What a spreadsheet takes for the start of a formula (OWASP, "CSV injection").
FORMULA_START = ("=", "+", "-", "@", "\t", "\r")
#: What makes a cell's text plain again in a spreadsheet: a leading apostrophe.
_SHIELD = "'"
#: What may follow a shield that :func:`csv_uncell` removes.
_SHIELDED = (*FORMULA_START, _SHIELD)


def _has_break(v: object) -> bool:
    return isinstance(v, str) and ("\r" in v or "\n" in v)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def csv_cell(value: Any) -> Any:
    """``value`` as it may stand in a CSV cell calibkit writes: a text that a spreadsheet
    would run as a formula (it begins with ``= + - @``, a tab or a carriage return and is
    not a number) gets a leading ``'``; so does a text that already begins with ``'`` and
    a formula character, so that :func:`read_csv_table` restores every text exactly.
    Numbers, negative ones too, are never altered."""
    if not isinstance(value, str) or not value:
        return value
    if value[0] in FORMULA_START and not _is_number(value):
        return _SHIELD + value
    if value[0] == _SHIELD and value[1:2] and value[1] in _SHIELDED:
        return _SHIELD + value
    return value


def csv_uncell(text: str) -> str:
    """The text :func:`csv_cell` shielded, as it was."""
    if text[:1] == _SHIELD and text[1:2] and text[1] in _SHIELDED:
        return text[1:]
    return text


def csv_text(
    header: Sequence[str], rows: Sequence[Sequence[Any]], *, lineterminator: str = "\r\n"
) -> str:
    """CSV text of a header and rows, every cell through :func:`csv_cell` (``\r\n`` line
    ends by default, as the csv module writes them; ``\n`` is kept only when no cell holds
    a line break, since the csv module quotes a cell with a lone ``\r`` only under
    ``\r\n``). Every CSV calibkit writes is made by this function or :func:`frame_csv`."""
    buf = _io.StringIO(newline="")
    w = csv.writer(buf, lineterminator="\r\n")
    head = [csv_cell(h) for h in header]
    body = [[csv_cell(c) for c in row] for row in rows]
    w.writerow(head)
    w.writerows(body)
    text = buf.getvalue()
    if lineterminator == "\r\n":
        return text
    breaks = any(_has_break(c) for row in [head, *body] for c in row)
    return text if breaks else text.replace("\r\n", lineterminator)


def frame_csv(df: Any, **kwargs: Any) -> str:
    """The CSV text of a pandas DataFrame (``df.to_csv(**kwargs)``) with every text cell
    and column name through :func:`csv_cell`."""
    from pandas.api.types import is_bool_dtype, is_numeric_dtype

    safe = df.rename(columns=lambda c: csv_cell(str(c)))
    text_cols = [
        c for c in safe.columns if not (is_numeric_dtype(safe[c]) or is_bool_dtype(safe[c]))
    ]
    if text_cols:
        safe = safe.copy()
        for c in text_cols:
            safe[c] = safe[c].map(csv_cell)
    if any(map(_has_break, safe.columns)) or any(_has_break(v) for c in text_cols for v in safe[c]):
        kwargs.setdefault("lineterminator", "\r\n")  # quoted only under \r\n (see csv_text)
    return str(safe.to_csv(None, **kwargs))


@dataclass(frozen=True)
class CsvTable:
    """A CSV file as header + rows of strings, with the file line of each row."""

    source: str
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    lines: tuple[int, ...]

    def index(self, name: str) -> int:
        """Position of column ``name``; an error listing the columns found otherwise."""
        try:
            return self.header.index(name)
        except ValueError:
            shown = ", ".join(self.header[:12]) + (", …" if len(self.header) > 12 else "")
            raise InputError(f"{self.source}: no column {name!r}; found: {shown}") from None

    def column(self, name: str) -> list[str]:
        i = self.index(name)
        return [r[i] for r in self.rows]

    def floats(self, names: Sequence[str], *, allow_empty: bool = False) -> np.ndarray:
        """Columns ``names`` as a float array (n_rows, len(names)); NaN or text is an error.
        With ``allow_empty`` an empty cell is NaN (e.g. the coordinates of a rejected row)."""
        idx = [self.index(n) for n in names]
        if not allow_empty:
            try:  # fast path; the loop below finds and names the offending cell
                fast = np.array([[row[i] for i in idx] for row in self.rows], dtype=float)
                if np.isfinite(fast).all():
                    return fast.reshape(len(self.rows), len(idx))
            except ValueError:
                pass
        out = np.empty((len(self.rows), len(idx)))
        for r, (row, line) in enumerate(zip(self.rows, self.lines, strict=True)):
            for c, i in enumerate(idx):
                cell = row[i].strip()
                if allow_empty and not cell:
                    out[r, c] = np.nan
                    continue
                try:
                    v = float(cell)
                except ValueError:
                    raise InputError(
                        f"{self.source}: line {line}, column {names[c]}: {cell!r} is not a number"
                    ) from None
                if not np.isfinite(v):
                    raise InputError(
                        f"{self.source}: line {line}, column {names[c]}: value is {cell or 'empty'}"
                    )
                out[r, c] = v
        return out


def read_csv_table(path: str | os.PathLike[str], *, keep_empty_rows: bool = False) -> CsvTable:
    """Read a CSV with a header row. Blank lines and lines starting with ``#`` are skipped,
    and so are rows of empty cells (``,,,``: spreadsheets write them) unless
    ``keep_empty_rows``.

    Raises
    ------
    InputError
        Missing file, empty file, a row with the wrong number of cells.
    """
    p = Path(path)
    text = read_text(p, what="CSV file", encoding="utf-8-sig", newline="")
    if "\x00" in text:
        raise InputError(f"{p}: not a text CSV file (it holds NUL bytes)")
    header: tuple[str, ...] | None = None
    rows: list[tuple[str, ...]] = []
    lines: list[int] = []
    for lineno, row in enumerate(csv.reader(_io.StringIO(text)), start=1):
        blank = all(not c.strip() for c in row)
        if (
            not row
            or (blank and (header is None or not keep_empty_rows))
            or row[0].lstrip().startswith("#")
        ):
            continue
        cells = tuple(csv_uncell(c.strip()) for c in row)
        if header is None:
            header = cells
            dup = sorted({h for h in header if header.count(h) > 1})
            if dup:
                raise InputError(f"{p}: duplicate column(s) {', '.join(dup)} in header")
            continue
        if len(cells) != len(header):
            raise InputError(
                f"{p}: line {lineno} has {len(cells)} cells, the header has {len(header)}"
            )
        rows.append(cells)
        lines.append(lineno)
    if header is None:
        raise InputError(f"{p}: empty file (expected a header row)")
    return CsvTable(str(p), header, tuple(rows), tuple(lines))


# --------------------------------------------------------------------------- pose tables


@dataclass(frozen=True)
class PoseTable:
    """A list of rigid transforms with optional string ids.

    Attributes
    ----------
    T : np.ndarray, shape (n, 4, 4)
        The transforms, translation in metres. Which frames they relate is the
        caller's knowledge (e.g. ``T_base_ee`` for a robot log); see ``name``.
    ids : tuple of str, optional
        Station/frame ids from the ``id`` column, if the file had one.
    name : str
        Transform name, e.g. ``"T_base_ee"``; informational.
    """

    T: np.ndarray
    ids: tuple[str, ...] | None = None
    name: str = "T"
    source: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        if self.ids is not None:
            seen: dict[str, int] = {}
            for i, k in enumerate(self.ids):
                if k in seen:
                    where = f"{self.source}: " if self.source else ""
                    raise InputError(
                        f"{where}id {k!r} appears twice (rows {seen[k] + 1} and {i + 1}); ids join "
                        "rows of different files, so each must be unique"
                    )
                seen[k] = i

    def __len__(self) -> int:
        return int(self.T.shape[0])

    def by_id(self) -> dict[str, np.ndarray]:
        if self.ids is None:
            return {str(i): self.T[i] for i in range(len(self))}
        return dict(zip(self.ids, self.T, strict=True))


_MATRIX_COLS = tuple(f"m{r}{c}" for r in range(4) for c in range(4))
_EULER_RE = re.compile(r"^euler_([A-Za-z]{3})_([123])_(deg|rad)$")


def _unique_ids(table: CsvTable) -> tuple[str, ...]:
    """The ``id`` column, every id non-empty and unique (the line of a repeat named)."""
    ids = tuple(table.column("id"))
    seen: dict[str, int] = {}
    for i, line in zip(ids, table.lines, strict=True):
        if not i:
            raise InputError(f"{table.source}: line {line}: empty id")
        if i in seen:
            raise InputError(f"{table.source}: line {line}: id {i!r} repeats line {seen[i]}")
        seen[i] = line
    return ids


def _translation_columns(
    header: Sequence[str], unit: str | None, source: str
) -> tuple[list[str], float]:
    for suffix, scale in (("_m", 1.0), ("_mm", 1e-3), ("_cm", 1e-2)):
        cols = [f"{a}{suffix}" for a in "xyz"]
        if all(c in header for c in cols):
            if unit is not None and LENGTH_UNITS_M[unit] != scale:
                raise InputError(
                    f"{source}: columns {cols[0]}… state their unit, which conflicts with "
                    f"the unit '{unit}' given"
                )
            return cols, scale
    if all(c in header for c in "xyz"):
        if unit is None:
            raise InputError(
                f"{source}: columns x, y, z do not state their unit: name them x_m,y_m,z_m "
                "(or x_mm,…) or pass the unit explicitly (--unit m|mm)"
            )
        return ["x", "y", "z"], LENGTH_UNITS_M[unit]
    raise InputError(
        f"{source}: missing translation columns x_m,y_m,z_m; found: {', '.join(header)}"
    )


def read_poses_csv(
    path: str | os.PathLike[str], *, unit: str | None = None, name: str = "T"
) -> PoseTable:
    """Read a pose CSV in any of the three forms (see the module docstring).

    Parameters
    ----------
    path : path-like
        The CSV file.
    unit : {'m', 'mm', 'cm'}, optional
        Translation unit for files whose columns do not state it (matrix form
        defaults to metres; unlabelled ``x,y,z`` require it).
    name : str
        Name recorded on the table, e.g. ``"T_base_ee"``.

    Raises
    ------
    InputError
        Missing columns (the message lists what was found), non-numeric cells
        or NaN (line and column), non-unit quaternions, non-rigid matrices,
        duplicate ids, an empty table.
    """
    from calibkit.geometry import (
        check_quaternion_xyzw,
        check_transform,
        make_transform,
        matrix_from_euler,
        matrix_from_quat_xyzw,
    )

    if unit is not None and unit not in LENGTH_UNITS_M:
        raise InputError(f"unknown length unit {unit!r}; use one of {', '.join(LENGTH_UNITS_M)}")
    table = read_csv_table(path)
    src = table.source
    header = table.header
    if not table.rows:
        raise InputError(f"{src}: no pose rows under the header")
    ids = _unique_ids(table) if "id" in header else None
    n = len(table.rows)
    euler_cols = sorted(
        (m.group(2), h, m.group(1), m.group(3)) for h in header if (m := _EULER_RE.match(h))
    )
    if all(c in header for c in _MATRIX_COLS):
        M = table.floats(_MATRIX_COLS).reshape(n, 4, 4)
        scale = LENGTH_UNITS_M[unit or "m"]
        for k, line in enumerate(table.lines):
            M[k] = check_transform(M[k], source=f"{src}: line {line}")
        M[:, :3, 3] *= scale
        T = M
    elif {"qx", "qy", "qz", "qw"} <= set(header):
        cols, scale = _translation_columns(header, unit, src)
        t = table.floats(cols) * scale
        q = table.floats(["qx", "qy", "qz", "qw"])
        for k, line in enumerate(table.lines):
            q[k] = check_quaternion_xyzw(q[k], source=f"{src}: line {line}")
        T = make_transform(matrix_from_quat_xyzw(q), t)
    elif len(euler_cols) == 3:
        seqs = {e[2] for e in euler_cols}
        units = {e[3] for e in euler_cols}
        if len(seqs) != 1 or len(units) != 1 or [e[0] for e in euler_cols] != ["1", "2", "3"]:
            raise InputError(
                f"{src}: Euler columns must be euler_SEQ_1_UNIT, euler_SEQ_2_UNIT, "
                f"euler_SEQ_3_UNIT with one sequence and unit; found {[e[1] for e in euler_cols]}"
            )
        cols, scale = _translation_columns(header, unit, src)
        t = table.floats(cols) * scale
        angles = table.floats([e[1] for e in euler_cols])
        in_deg = units.pop() == "deg"
        big = np.argwhere(np.abs(angles) > 2 * np.pi + 1e-9) if not in_deg else np.empty((0, 2))
        if len(big):
            r, c = (int(v) for v in big[0])
            raise InputError(
                f"{src}: line {table.lines[r]}, {euler_cols[c][1]} = {angles[r, c]:g} rad is more "
                "than a full turn: these look like degrees (name the columns …_deg)"
            )
        R = matrix_from_euler(angles, seqs.pop(), degrees=in_deg)
        T = make_transform(R, t)
    else:
        missing = [c for c in ("qx", "qy", "qz", "qw") if c not in header]
        raise InputError(
            f"{src}: not a pose table: missing column(s) {', '.join(missing)} (quaternion form "
            f"x_m,y_m,z_m,qx,qy,qz,qw), nor m00…m33 (matrix form) nor euler_SEQ_k_UNIT columns; "
            f"found: {', '.join(header)}"
        )
    return PoseTable(T=T, ids=ids, name=name, source=src)


@dataclass(frozen=True)
class PositionTable:
    """Measured 3-D points, one per station: ``P`` (n, 3) m, ``ids`` (joins them to a
    joint log), the frame they are in (``name``, e.g. ``p_tracker``)."""

    P: np.ndarray
    ids: tuple[str, ...]
    name: str = "p"
    source: str = field(default="", compare=False)

    def __len__(self) -> int:
        return int(self.P.shape[0])


#: Farthest a measured position may be from its instrument (m): laser trackers reach ~80 m.
MAX_POSITION_M = 100.0


def read_positions_csv(
    path: str | os.PathLike[str], *, unit: str | None = None, name: str = "p_tracker"
) -> PositionTable:
    """A point per station (a laser tracker's reflector, a mocap marker): columns ``id``
    and ``x_mm,y_mm,z_mm`` (or ``x_m…``, ``x_cm…``; unlabelled ``x,y,z`` with ``unit``).
    Every id unique and non-empty, every cell a finite number; values beyond
    :data:`MAX_POSITION_M` are refused as millimetres in metre columns."""
    if unit is not None and unit not in LENGTH_UNITS_M:
        raise InputError(f"unknown length unit {unit!r}; use one of {', '.join(LENGTH_UNITS_M)}")
    table = read_csv_table(path)
    src = table.source
    if not table.rows:
        raise InputError(f"{src}: no position rows under the header")
    if "id" not in table.header:
        raise InputError(
            f"{src}: an id column is needed (it pairs each position with its joint row); "
            f"found: {', '.join(table.header)}"
        )
    cols, scale = _translation_columns(table.header, unit, src)
    ids = _unique_ids(table)
    P = table.floats(cols) * scale
    far = np.nonzero(np.linalg.norm(P, axis=1) > MAX_POSITION_M)[0]
    if len(far):
        k = int(far[0])
        raise InputError(
            f"{src}: line {table.lines[k]}: a position {np.linalg.norm(P[k]):.4g} m from the "
            f"instrument; these look like millimetres (name the columns x_mm,y_mm,z_mm)"
        )
    return PositionTable(P, ids, name, src)


POSE_FORMS = ("quat", "matrix", "euler")


def write_poses_csv(
    path: str | os.PathLike[str],
    table: PoseTable,
    *,
    form: str = "quat",
    euler_seq: str = "ZYX",
    degrees: bool = True,
    precision: int = 12,
) -> None:
    """Write a pose table atomically in the ``quat``, ``matrix`` or ``euler`` form (metres)."""
    from calibkit.geometry import euler_from_matrix, quat_xyzw_from_matrix

    if form not in POSE_FORMS:
        raise InputError(f"unknown pose form {form!r}; use one of {', '.join(POSE_FORMS)}")
    T = np.asarray(table.T, dtype=float).reshape(-1, 4, 4)
    fmt = f"{{:.{precision}g}}"
    if form == "quat":
        header = ["x_m", "y_m", "z_m", "qx", "qy", "qz", "qw"]
        vals = np.hstack([T[:, :3, 3], quat_xyzw_from_matrix(T[:, :3, :3])])
    elif form == "matrix":
        header = list(_MATRIX_COLS)
        vals = T.reshape(-1, 16)
    else:
        u = "deg" if degrees else "rad"
        header = ["x_m", "y_m", "z_m"] + [f"euler_{euler_seq}_{k}_{u}" for k in (1, 2, 3)]
        vals = np.hstack([T[:, :3, 3], euler_from_matrix(T[:, :3, :3], euler_seq, degrees=degrees)])
    if table.ids is not None:
        header = ["id", *header]
    rows = []
    for k, row in enumerate(vals):
        cells = [fmt.format(float(v)) for v in row]
        rows.append([table.ids[k], *cells] if table.ids is not None else cells)
    with atomic_write(path, newline="") as fh:
        fh.write(csv_text(header, rows, lineterminator="\n"))
