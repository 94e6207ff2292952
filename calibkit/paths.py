"""Safe paths: what calibkit reads and where it writes.

**Inputs** are regular files (a FIFO, socket or device named ``camera.yaml`` would hang a
reader) of bounded size: :func:`input_file`, :func:`read_text`.

**Outputs** never replace or delete anything calibkit did not write:

* :func:`check_output_file` / :func:`check_output_dir` run *before* any computation: the
  folder exists (or can be made) and is writable, the name is not too long, a file
  output is not a folder, and no output is, contains or lies inside an input.
* Files are written to a temporary beside the target and renamed onto it
  (:func:`atomic_path`, :func:`atomic_write`); several outputs of one command are
  committed together at the end (:func:`atomic_outputs`).
* An output that is a *stream* — ``-`` (standard output), a character device such as
  ``/dev/null`` or a terminal, a named pipe, or a link to one (``/dev/stdout``) — is never
  renamed over: it is written through (the finished temporary, made in the system's
  temporary folder, is copied into it at commit). A link to a regular file is followed
  (the file it names is replaced, the link stays). Block devices and sockets are refused.
* An output *folder* (:func:`atomic_dir`) is built in a temporary folder. If the target
  does not exist, or is empty, the temporary folder becomes it. If it exists and holds
  files, those must all be calibkit's own — listed in the folder's manifest
  (:data:`MANIFEST`) by an earlier run — or ``force`` must be given; then only the files
  this run writes are replaced, stale files of an earlier calibkit run are removed, and
  every other file stays. Commits into one folder are serialised by a lock, so two
  writers both finish.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import stat
import tempfile
import threading
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import IO, Any

from calibkit.errors import InputError

__all__ = [
    "MANIFEST",
    "MAX_TEXT_BYTES",
    "STDOUT",
    "OutputPlan",
    "OutputSet",
    "atomic_dir",
    "atomic_outputs",
    "atomic_path",
    "atomic_write",
    "check_output_dir",
    "check_output_file",
    "input_file",
    "native_stderr_captured",
    "output_kind",
    "read_text",
    "reset_stdout_flag",
    "writes_stdout",
]

#: The file an output folder's manifest lives in: the relative paths calibkit wrote there.
MANIFEST = ".calibkit-files.json"
#: Largest text input read whole (YAML, CSV, XML, JSON): 256 MiB.
MAX_TEXT_BYTES = 256 * 1024 * 1024
#: Characters a temporary file adds to its target's name.
_TEMP_SLACK = 24

PathLike = str | os.PathLike[str]


# --------------------------------------------------------------------------- inputs


def _a(what: str) -> str:
    first = what.split(" ")[0]
    # acronyms spoken by letter: "a URDF", "a YAML"; "an MRCAL", "an RGB" start with a vowel sound
    vowel = first[:1].lower() in "aeiou" if not first.isupper() else first[:1] in "AEFHILMNORSX"
    return f"{'an' if vowel else 'a'} {what}"


def input_file(path: PathLike, what: str = "file") -> Path:
    """``path`` as a readable regular file; an :class:`InputError` for a missing file, a
    folder, a FIFO / socket / device, or a file the user may not read."""
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise InputError(f"{p}: file not found") from None
    except OSError as exc:
        raise InputError(f"{p}: cannot read it ({exc.strerror})") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"{p}: is a folder, expected {_a(what)}")
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"{p}: not a regular file (a pipe, socket or device); expected {_a(what)}")
    if not os.access(p, os.R_OK):
        raise InputError(f"{p}: no permission to read it")
    return p


def read_text(
    path: PathLike,
    *,
    what: str = "file",
    max_bytes: int = MAX_TEXT_BYTES,
    encoding: str = "utf-8",
    newline: str | None = None,
) -> str:
    """The text of a regular file of at most ``max_bytes`` (an error names the limit);
    ``newline`` as for :func:`open` (``""`` keeps line ends as they are, for CSV)."""
    p = input_file(path, what)
    size = p.stat().st_size
    if size > max_bytes:
        raise InputError(
            f"{p}: {size / 2**20:.0f} MiB is larger than {_a(what)} can be here ({max_bytes / 2**20:.0f} MiB)"
        )
    try:
        with open(p, encoding=encoding, newline=newline) as fh:
            return fh.read()
    except UnicodeDecodeError as exc:
        raise InputError(
            f"{p}: not UTF-8 text (byte {exc.start}: {exc.reason}); save it as UTF-8"
        ) from None
    except OSError as exc:
        raise InputError(f"{p}: cannot read it ({exc.strerror})") from None


@contextlib.contextmanager
def native_stderr_captured() -> Iterator[list[str]]:
    """Capture what C/C++ code writes to file descriptor 2 during the block (pinocchio's
    URDF parser, OpenCV) instead of letting it reach the terminal; the yielded list gets
    the captured text when the block ends."""
    captured: list[str] = []
    try:
        fd = os.dup(2)
    except OSError:  # no stderr at all
        yield captured
        return
    with tempfile.TemporaryFile() as tmp:
        try:
            os.dup2(tmp.fileno(), 2)
            yield captured
        finally:
            os.dup2(fd, 2)
            os.close(fd)
            tmp.seek(0)
            captured.append(tmp.read().decode("utf-8", "replace"))


# --------------------------------------------------------------------------- pre-flight checks


def _resolved(p: Path) -> Path:
    try:
        return p.resolve()
    except OSError:
        return p.absolute()


#: The output name that means standard output.
STDOUT = "-"


def output_kind(p: PathLike) -> str:
    """What writing ``p`` means: ``"stdout"`` (``-``), ``"stream"`` (an existing character
    device or named pipe, also through links: written through, never renamed over) or
    ``"file"`` (a regular file, new or replaced atomically); an :class:`InputError` for a
    block device, socket or other special file."""
    if str(p) == STDOUT:
        return "stdout"
    try:
        st = os.stat(p)  # follows links: /dev/stdout -> /proc/self/fd/1 -> the pipe
    except OSError:
        return "file"
    if stat.S_ISREG(st.st_mode) or stat.S_ISDIR(st.st_mode):
        return "file"
    if stat.S_ISCHR(st.st_mode) or stat.S_ISFIFO(st.st_mode):
        return "stream"
    what = "a block device" if stat.S_ISBLK(st.st_mode) else "a socket or special file"
    raise InputError(
        f"{p}: is {what}; calibkit writes regular files, character devices (/dev/null), "
        "pipes and standard output (-)"
    )


def _final(p: Path) -> Path:
    """The path a regular-file output is renamed onto: a link's target (the link stays a
    link), else ``p`` itself."""
    return _resolved(p) if p.is_symlink() else p


_stdout_planned = False


def writes_stdout() -> bool:
    """Whether an output planned in this process goes to standard output (``-`` or a link
    to it): a command then prints its summary on stderr, not into the data."""
    return _stdout_planned


def reset_stdout_flag() -> None:
    """Forget the outputs planned so far (called at the start of each command)."""
    global _stdout_planned
    _stdout_planned = False


def _note_stdout(p: Path, kind: str) -> None:
    global _stdout_planned
    if kind == "stdout":
        _stdout_planned = True
        return
    with contextlib.suppress(OSError):
        if os.path.samefile(p, "/dev/stdout"):
            _stdout_planned = True


def _same_file(a: Path, b: Path) -> bool:
    """Whether two existing paths are one file (hard links, bind mounts)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _check_distinct(out: Path, inputs: Sequence[PathLike | None], *, folder: bool) -> None:
    """No output is an input, holds one (an output folder) or lies inside an input folder."""
    ro = _resolved(out)
    for inp in inputs:
        if inp is None:
            continue
        ri = _resolved(Path(inp))
        if ro == ri or _same_file(out, Path(inp)):
            raise InputError(f"{out}: is also an input ({inp}); write the output somewhere else")
        if folder and ri.is_relative_to(ro):
            raise InputError(f"{out}: holds the input {inp}; write the output somewhere else")
        if ro.is_relative_to(ri) and Path(inp).is_dir():
            raise InputError(
                f"{out}: is inside the input folder {inp}; write the output somewhere else"
            )


def _check_name(p: Path) -> None:
    parent = p.parent if str(p.parent) else Path(".")
    try:
        limit = os.pathconf(parent if parent.exists() else ".", "PC_NAME_MAX")
    except (OSError, ValueError):
        limit = 255
    if len(os.fsencode(p.name)) + _TEMP_SLACK > limit:
        raise InputError(
            f"{p}: the file name is too long ({len(p.name)} characters; at most {limit - _TEMP_SLACK})"
        )


def _writable_folder(folder: Path, what: Path) -> None:
    if not folder.is_dir():
        raise InputError(f"{what}: {folder} is not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"{what}: no permission to write in {folder}")


def check_output_file(path: PathLike, *, inputs: Sequence[PathLike | None] = ()) -> Path:
    """An output file that can be written: its folder exists and is writable, the name fits,
    it is not a folder and not one of ``inputs`` (nor inside an input folder)."""
    p = Path(path)
    if p.is_dir():
        raise InputError(f"{p}: is a folder; give the output a file name")
    kind = output_kind(p)
    if kind != "file":
        if kind == "stream" and not os.access(p, os.W_OK):
            raise InputError(f"{p}: no permission to write to it")
        _check_distinct(p, inputs, folder=False)
        _note_stdout(p, kind)
        return p
    p_final = _final(p)
    if p_final != p:  # a link: the file it names is the one written
        check_output_file(p_final, inputs=inputs)
        _check_distinct(p, inputs, folder=False)
        return p
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.exists():
        raise InputError(f"{p}: output folder {parent} does not exist")
    _writable_folder(parent, p)
    _check_name(p)
    _check_distinct(p, inputs, folder=False)
    return p


def _digest(p: Path) -> str:
    """SHA-256 of a file (of a symlink's target path, for a link)."""
    import hashlib

    h = hashlib.sha256()
    if p.is_symlink():
        h.update(os.fsencode(os.readlink(p)))
        return h.hexdigest()
    with open(p, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _manifest(folder: Path) -> dict[str, str | None]:
    """What an earlier calibkit run wrote into ``folder``: relative path → SHA-256 of the
    file as written (None from a manifest without digests)."""
    m = folder / MANIFEST
    try:
        files = json.loads(m.read_text(encoding="utf-8")).get("files", {})
    except (OSError, ValueError, AttributeError):
        return {}
    if isinstance(files, list):
        return {str(f): None for f in files}
    if isinstance(files, dict):
        return {str(k): (str(v) if v else None) for k, v in files.items()}
    return {}


def _unchanged(folder: Path, rel: str, digest: str | None) -> bool:
    """Whether ``folder/rel`` is still what calibkit wrote there."""
    try:
        return digest is None or _digest(folder / rel) == digest
    except OSError:
        return False


def _files(folder: Path) -> set[str]:
    top = folder / MANIFEST
    return {
        str(p.relative_to(folder))
        for p in folder.rglob("*")
        if (p.is_file() or p.is_symlink())
        and p != top
        and not (p.parent == folder and p.name.startswith(f".{MANIFEST}."))
    }


def _foreign(folder: Path) -> list[str]:
    """Files in ``folder`` that are not calibkit's: not listed in its manifest, or changed
    since calibkit wrote them (a hand edit is the user's file now)."""
    owned = _manifest(folder)
    return sorted(
        rel for rel in _files(folder) if rel not in owned or not _unchanged(folder, rel, owned[rel])
    )


def _foreign_message(folder: Path, foreign: list[str], owned: Mapping[str, str | None]) -> str:
    first = foreign[0]
    why = "changed since calibkit wrote it" if first in owned else "not written there by calibkit"
    return (
        f"{folder}: exists and holds {len(foreign)} file(s) calibkit did not write there or that "
        f"were changed since (first: {first}, {why}); give a new or empty folder, or --force to "
        "replace only the files this run writes"
    )


def check_output_dir(
    path: PathLike, *, inputs: Sequence[PathLike | None] = (), force: bool = False
) -> Path:
    """An output folder calibkit may write: not an input (nor holding or inside one), its
    nearest existing ancestor writable, and — unless ``force`` — holding no files but those
    an earlier calibkit run wrote there (its manifest)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise InputError(f"{p}: exists and is not a folder")
    _check_distinct(p, inputs, folder=True)
    _check_name(p)
    anc = p if p.exists() else next((a for a in p.absolute().parents if a.exists()), Path("/"))
    _writable_folder(anc, p)
    if p.is_dir() and not force:
        with _locked(p):  # a writer commits under this lock: its files and manifest agree
            foreign = _foreign(p)
            if foreign:
                raise InputError(_foreign_message(p, foreign, _manifest(p)))
    return p


# --------------------------------------------------------------------------- atomic files


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _temp_beside(target: Path) -> Path:
    """A new empty temporary file beside ``target``, keeping its suffix (writers such as
    ``cv2.FileStorage`` or matplotlib choose the format from it)."""
    if output_kind(target) != "file":  # never a temporary in /dev or /proc/self/fd
        fd, tmp = tempfile.mkstemp(prefix=".calibkit-out.", suffix=f".tmp{target.suffix}")
        os.close(fd)
        return Path(tmp)
    target = _final(target)
    if target.parent and not target.parent.exists():
        raise InputError(f"{target}: output folder {target.parent} does not exist")
    fd, tmp = tempfile.mkstemp(
        prefix=f".{target.name}.", suffix=f".tmp{target.suffix}", dir=target.parent or "."
    )
    os.close(fd)
    return Path(tmp)


def _rename_onto(tmp: Path, target: Path) -> None:
    """Move a written temporary onto its target (mkstemp made it 0600: give it the
    permissions a plain ``open()`` would); a stream target (standard output, a device, a
    pipe) gets the temporary's bytes written into it instead, and is never replaced."""
    kind = output_kind(target)
    if kind == "file":
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, _final(target))
        return
    try:
        data = tmp.read_bytes()
        if kind == "stdout":
            import sys

            sys.stdout.flush()
            buf = getattr(sys.stdout, "buffer", None)
            if buf is not None:
                buf.write(data)
                buf.flush()
            else:  # a text stream without bytes (a test's StringIO)
                sys.stdout.write(data.decode("utf-8", "replace"))
        else:
            with open(target, "wb") as fh:  # a device or pipe: no truncation, no rename
                fh.write(data)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


@contextlib.contextmanager
def atomic_path(path: PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    The temporary file keeps the target's suffix (writers such as ``cv2.FileStorage`` or
    matplotlib choose the format from it). If the block raises, the temporary file is
    removed and ``path`` is untouched.
    """
    target = Path(path)
    tmp_path = _temp_beside(target)
    try:
        yield tmp_path
        _rename_onto(tmp_path, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise


@contextlib.contextmanager
def atomic_write(
    path: PathLike, mode: str = "w", *, newline: str | None = None
) -> Iterator[IO[Any]]:
    """Open a temporary file for writing; it replaces ``path`` only if the block succeeds."""
    with atomic_path(path) as tmp:
        kwargs: dict[str, Any] = {} if "b" in mode else {"encoding": "utf-8", "newline": newline}
        with open(tmp, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())


# --------------------------------------------------------------------------- atomic folders


@contextlib.contextmanager
def _locked(folder: Path) -> Iterator[None]:
    """An exclusive lock on ``folder`` for the block (serialises commits into it)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def _write_manifest(folder: Path, files: Mapping[str, str | None]) -> None:
    """The manifest of ``folder`` (relative path → SHA-256 as written), replaced
    atomically (a concurrent reader sees the old one or the new one)."""
    tmp = folder / f".{MANIFEST}.{os.getpid()}.{threading.get_ident()}.tmp"
    doc = {"written_by": "calibkit", "files": dict(sorted(files.items()))}
    tmp.write_text(json.dumps(doc, indent=1) + "\n")
    os.replace(tmp, folder / MANIFEST)


def _commit_dir(tmp: Path, target: Path, *, force: bool, manifest: bool) -> None:
    """Put the files of ``tmp`` into ``target`` (see the module docstring)."""
    new = {rel: _digest(tmp / rel) for rel in sorted(_files(tmp))}
    if manifest:
        _write_manifest(tmp, new)
    os.chmod(tmp, 0o777 & ~_umask())
    try:
        os.rename(tmp, target)  # target absent or empty: the temporary folder becomes it
        return
    except OSError:
        if not target.is_dir():
            raise
    with _locked(target):
        owned = _manifest(target)
        foreign = _foreign(target)
        if foreign and not force:
            raise InputError(_foreign_message(target, foreign, owned))
        if manifest:  # first claim every file about to appear, so no reader sees a stranger
            _write_manifest(target, {**owned, **new})
        for rel in new:
            dest = target / rel
            dest.parent.mkdir(parents=True, exist_ok=True)
            os.replace(tmp / rel, dest)
        for rel in sorted(set(owned) - set(new)):  # stale outputs of an earlier calibkit run,
            if rel not in foreign:  # unless edited since: then they are the user's
                with contextlib.suppress(FileNotFoundError, IsADirectoryError):
                    (target / rel).unlink()
        if manifest:
            _write_manifest(target, new)
    shutil.rmtree(tmp, ignore_errors=True)


def _temp_folder_beside(target: Path) -> tuple[Path, list[Path]]:
    """A new temporary folder beside ``target``, making its missing parents (an output
    folder may be new, with its parents); returns it and the parents made."""
    parent = target.parent if str(target.parent) else Path(".")
    made = []
    for p in [parent, *parent.parents]:
        if p.exists():
            break
        made.append(p)
    parent.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=parent)), made


def _remove_empty(folders: Sequence[Path]) -> None:
    """Remove folders made for outputs that were not written (innermost first, if empty)."""
    for p in sorted(folders, key=lambda q: len(q.parts), reverse=True):
        with contextlib.suppress(OSError):
            p.rmdir()


@contextlib.contextmanager
def atomic_dir(
    path: PathLike,
    *,
    force: bool = False,
    manifest: bool = True,
    inputs: Sequence[PathLike | None] = (),
) -> Iterator[Path]:
    """Yield a temporary folder beside ``path``; its files go into ``path`` only if the
    block succeeds (see the module docstring for an existing folder). Missing parent
    folders are created. ``manifest`` records what was written, so that a later run may
    replace it without ``force``."""
    target = Path(path)
    check_output_dir(target, inputs=inputs, force=force)
    tmp, made = _temp_folder_beside(target)
    try:
        yield tmp
        _commit_dir(tmp, target, force=force, manifest=manifest)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_empty(made)
        raise


# --------------------------------------------------------------------------- several outputs


class OutputSet:
    """Several outputs committed together: :meth:`path` gives the temporary path a writer
    writes a file to, :meth:`folder` a temporary folder; when the block of
    :func:`atomic_outputs` succeeds each is moved onto its target, when it fails (an
    exception, Ctrl-C, SIGTERM) none is and the temporaries go."""

    def __init__(self, *, force: bool = False) -> None:
        self.force = force
        self._made: list[Path] = []  # parent folders made for output folders
        self._files: list[tuple[Path, Path]] = []
        self._dirs: list[tuple[Path, Path, bool, bool]] = []

    def path(self, target: PathLike) -> Path:
        """A temporary path beside ``target`` (same suffix) for a writer to write to."""
        t = Path(target)
        tmp = _temp_beside(t)
        self._files.append((tmp, t))
        return tmp

    def folder(self, target: PathLike, *, force: bool | None = None, manifest: bool = True) -> Path:
        """A temporary folder beside ``target`` for a writer to fill (see :func:`atomic_dir`);
        ``force`` defaults to the set's."""
        t = Path(target)
        force = self.force if force is None else force
        check_output_dir(t, force=force)
        tmp, made = _temp_folder_beside(t)
        self._made += made
        self._dirs.append((tmp, t, force, manifest))
        return tmp

    def _commit(self) -> None:
        for tmp, target in self._files:
            if tmp.exists():  # a writer may have been planned and not called
                _rename_onto(tmp, target)
        for tmp, target, force, manifest in self._dirs:
            _commit_dir(tmp, target, force=force, manifest=manifest)
        self._files, self._dirs = [], []

    def _discard(self) -> None:
        for tmp, _ in self._files:
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
        for tmp, *_ in self._dirs:
            shutil.rmtree(tmp, ignore_errors=True)
        _remove_empty(self._made)
        self._made = []
        self._files, self._dirs = [], []


@contextlib.contextmanager
def atomic_outputs(*, force: bool = False) -> Iterator[OutputSet]:
    """Write several outputs all or nothing (see :class:`OutputSet`)."""
    outs = OutputSet(force=force)
    try:
        yield outs
        outs._commit()
    except BaseException:
        outs._discard()
        raise


class OutputPlan:
    """The outputs of one command, checked before it computes anything and written together.

    ``plan.file(path)`` / ``plan.folder(path)`` run the pre-flight checks (see
    :func:`check_output_file`, :func:`check_output_dir`) against the command's ``inputs``
    and the outputs already planned; ``with plan.writing() as outs:`` then gives the
    :class:`OutputSet` whose temporaries become the outputs when the block succeeds.
    ``None`` paths (an option not given) are passed through, so a command plans every
    option it has in one line each.
    """

    def __init__(self, inputs: Sequence[PathLike | None] = (), *, force: bool = False) -> None:
        self.inputs: list[Path] = [Path(p) for p in inputs if p is not None]
        self.force = force
        self.planned: list[Path] = []

    def _unique(self, p: Path) -> None:
        rp = _resolved(p)
        for q in self.planned:
            rq = _resolved(q)
            if rp == rq:
                raise InputError(f"{p}: is also the output {q}; give each output its own path")
            if rp.is_relative_to(rq) or rq.is_relative_to(rp):
                inner, outer = (p, q) if rp.is_relative_to(rq) else (q, p)
                raise InputError(
                    f"{inner}: is inside the output folder {outer}, which calibkit writes as a whole; "
                    "put it beside the folder"
                )
        self.planned.append(p)

    def file(
        self, path: PathLike | None, *, suffixes: Sequence[str] = (), what: str = "output files"
    ) -> Path | None:
        """Plan an output file (``suffixes``: the extensions ``what`` may have)."""
        if path is None:
            return None
        p = Path(path)
        check_output_file(p, inputs=self.inputs)
        if suffixes and p.suffix.lower() not in suffixes:
            ends = (
                suffixes[0]
                if len(suffixes) == 1
                else f"{', '.join(suffixes[:-1])} or {suffixes[-1]}"
            )
            raise InputError(f"{p}: {what} end in {ends}")
        self._unique(p)
        return p

    def folder(self, path: PathLike | None) -> Path | None:
        """Plan an output folder (written with a manifest, see :func:`atomic_dir`)."""
        if path is None:
            return None
        p = Path(path)
        check_output_dir(p, inputs=self.inputs, force=self.force)
        self._unique(p)
        return p

    @contextlib.contextmanager
    def writing(self) -> Iterator[OutputSet]:
        """The :class:`OutputSet` the planned outputs are written through."""
        with atomic_outputs(force=self.force) as outs:
            yield outs
