"""Files: atomic writes (readers see the old file or the whole new one, never half of it) with the
process's umask, .npz reading that refuses a damaged file in one line, TOML reading with one-line
errors that name the kind of file, and the lock a live run holds on its directory."""

from __future__ import annotations

import os
import shutil
import tempfile
import threading
import tomllib
import zipfile
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

try:
    import fcntl
except ImportError:  # not on Windows
    fcntl = None  # type: ignore[assignment]

from .errors import ConfigError, RunDirError

_UMASK_LOCK = threading.Lock()

# every file a run directory may hold (docs/rundir.md); no command's output may replace one of them
RUN_FILES = ("config.toml", "run.json", "history.csv", "best.json", "checkpoint.npz", "archive.npz", "init.npz",
             "analysis.json", "seeds.json", "repertoire.json")


def umask() -> int:
    """The process's umask (read by setting it and putting it back, under a lock)."""
    with _UMASK_LOCK:
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


def atomic_write(path: Path, write: Callable[[Path], None]) -> None:
    """Call write(tmp) on a temporary file beside `path` (named .NAME.*.tmp), flush it to disk,
    then rename it over `path`. A writer killed midway leaves `path` as it was. The file gets the
    mode a plain open() would give it (0666 less the umask), not mkstemp's 0600."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        write(tmp_path)
        os.chmod(tmp_path, 0o666 & ~umask())
        with open(tmp_path, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def write_text(path: Path, text: str) -> None:
    """`atomic_write` of a text file."""
    atomic_write(path, lambda p: p.write_text(text))


def atomic_folder(path: Path, fill: Callable[[Path], None]) -> None:
    """Call fill(tmp) on a new temporary folder beside `path`, then rename it to `path` (which must not
    exist, or be an empty folder). A fill that fails or is killed leaves `path` as it was; the folder
    gets the mode of a plain mkdir (0777 less the umask)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp"))
    try:
        fill(tmp)
        os.chmod(tmp, 0o777 & ~umask())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)


def check_output(path: str | Path, flag: str, overwrite: bool = True) -> Path:
    """An output file a command may write: ConfigError if it is a file of a run directory or an export
    folder (a RUN_FILES name beside a config.toml), a folder, or (overwrite False) any file that exists."""
    p = Path(path)
    if p.is_dir():
        raise ConfigError(f"{flag} {str(p)!r} is invalid: it is a folder; give a file name")
    if p.name in RUN_FILES and (p.parent / "config.toml").exists():
        raise ConfigError(f"{flag} {str(p)!r} is invalid: it is a file of the run directory {str(p.parent)!r}, "
                          "which no output replaces; write it elsewhere")
    if not overwrite and p.exists():
        raise ConfigError(f"{flag} {str(p)!r} is invalid: the file exists (pass --force to replace it)")
    return p


NPY_MAGIC = b"\x93NUMPY"
ZIP_MAGICS = (b"PK\x03\x04", b"PK\x05\x06")  # a zip's first entry, or an empty zip's end record


def _declared_sizes_fit(p: Path) -> str | None:
    """Why the .npz `p` cannot be what its arrays' headers declare (an array larger than the data its member
    holds: a truncated or crafted file, which np.load would first allocate in full), or None. Reads the
    headers alone."""
    with zipfile.ZipFile(p) as archive:
        for info in archive.infolist():
            with archive.open(info) as fh:
                version = np.lib.format.read_magic(fh)
                if version == (1, 0):
                    shape, _, dtype = np.lib.format.read_array_header_1_0(fh)
                else:
                    shape, _, dtype = np.lib.format.read_array_header_2_0(fh)
                header = fh.tell()
            if dtype.hasobject:
                return f"{info.filename} holds pickled (object) data, which cpgwalk never reads"
            declared = int(np.prod(shape, dtype=np.float64)) * dtype.itemsize
            if declared > info.file_size - header:
                return (f"{info.filename} declares a {shape} array of {declared} bytes but holds "
                        f"{info.file_size - header}: it is truncated or damaged")
    return None


def read_npz(path: str | Path, kind: str) -> dict[str, np.ndarray]:
    """Every array of the .npz file `path`, read with no pickle; RunDirError ("<kind> PATH cannot be
    read: ...") for a file that is missing, truncated, damaged (a CRC), empty, not an .npz, holds an object
    array, or declares arrays larger than the data it holds."""
    p = Path(path)
    try:
        with open(p, "rb") as fh:
            magic = fh.read(6)
        if magic.startswith(NPY_MAGIC):
            raise RunDirError(f"{kind} {p} cannot be read: it is a single .npy array, not an .npz archive")
        if not magic.startswith(ZIP_MAGICS):
            raise RunDirError(f"{kind} {p} cannot be read: it is not an .npz file" +
                              (" (it is empty)" if not magic else ""))
        why = _declared_sizes_fit(p)
        if why is not None:
            raise RunDirError(f"{kind} {p} cannot be read: {why}")
        z = np.load(p, allow_pickle=False)
        if not isinstance(z, np.lib.npyio.NpzFile):
            raise RunDirError(f"{kind} {p} cannot be read: it is a single .npy array, not an .npz archive")
        with z:
            return {k: z[k].copy() for k in z.files}
    except FileNotFoundError:
        raise RunDirError(f"{kind} {p} does not exist") from None
    except IsADirectoryError:
        raise RunDirError(f"{kind} {p} cannot be read: it is a folder") from None
    except MemoryError:
        raise RunDirError(f"{kind} {p} cannot be read: its arrays do not fit in memory") from None
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as exc:
        why = str(exc) or type(exc).__name__
        if isinstance(exc, (EOFError, zipfile.BadZipFile, zlib.error)):
            why = f"it is truncated, empty or not an .npz file ({why})"
        elif "pickled" in why:
            why = "it is not an .npz file, or holds pickled (object) data, which cpgwalk never reads"
        raise RunDirError(f"{kind} {p} cannot be read: {why}") from None


def read_toml(path: str | Path, kind: str) -> dict[str, Any]:
    """The parsed table of `path`; ConfigError ("<kind> file '...' does not exist", ...) otherwise."""
    p = Path(path)
    try:
        return tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{kind} file {str(p)!r} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{kind} file {str(p)!r} cannot be read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{kind} file {str(p)!r} is not valid TOML: {exc}") from None


LOCK_NAME = ".lock"  # RUN/.lock: held (flock) by the process writing the run directory
_HELD: dict[Path, int] = {}  # this process's locks: run directory -> the lock file's descriptor


def run_in_use(run_dir: str | Path) -> int | None:
    """The process id of another live process that holds `run_dir`'s lock (0 if it wrote none), else
    None. Touches nothing. A run that was killed holds no lock: the system drops it with the process."""
    run = Path(run_dir).resolve()
    path = run / LOCK_NAME
    if fcntl is None or run in _HELD or not path.is_file():
        return None
    with open(path) as fh:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            text = fh.read().strip()
            return int(text) if text.isdigit() else 0
        fcntl.flock(fh.fileno(), fcntl.LOCK_UN)
    return None


def lock_run_dir(run_dir: str | Path) -> None:
    """Create `run_dir` (and its parents) if needed and take its lock for this process, RunDirError if
    another process holds it. `unlock_run_dir` gives it back; so does the end of the process."""
    run = Path(run_dir).resolve()
    if run in _HELD:
        return
    run.mkdir(parents=True, exist_ok=True)
    if fcntl is None:  # no advisory locks on this system (Windows): the directory is not guarded
        return
    fd = os.open(run / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        text = os.pread(fd, 32, 0).decode(errors="replace").strip()
        os.close(fd)
        raise RunDirError(in_use_message(run_dir, int(text) if text.isdigit() else 0)) from None
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    _HELD[run] = fd


def holds_lock(run_dir: str | Path) -> bool:
    """Whether this process holds `run_dir`'s lock (`lock_run_dir`)."""
    return Path(run_dir).resolve() in _HELD


def unlock_run_dir(run_dir: str | Path) -> None:
    """Give back this process's lock on `run_dir` (nothing if it holds none)."""
    fd = _HELD.pop(Path(run_dir).resolve(), None)
    if fd is not None:
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)


def in_use_message(run_dir: str | Path, pid: int) -> str:
    who = f"process {pid}" if pid else "another process"
    return (f"run directory {run_dir} is in use: {who} is writing it (a cpgwalk evolve still running); wait for it "
            "to finish, or stop it and pass --resume")
