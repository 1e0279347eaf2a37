"""The one way this package writes a file: never half-written, never through a planted link.

Every result file (summary, time series, snapshots, images, tables) is written to a unique
temporary file made with ``O_CREAT | O_EXCL | O_NOFOLLOW`` in the target's own folder (so the
rename cannot cross file systems and no other process or planted symlink owns that name),
flushed and ``fsync``-ed, given the usual permissions, then renamed over the target with
``os.replace`` (atomic on POSIX). On any error, a full disk included, the temporary file is
removed and the target is left as it was.

Links. Writes happen below an *output root*: the folder the user named (``run --out``, a
sweep's ``--out``, a run folder given to ``render`` or ``plot``), set by :func:`output_root`
(or :func:`writes_below` on the entry points) and otherwise the target's own folder. The root
itself may be a link (that is the user's choice, e.g. ``--out`` on a scratch disk); below it
no link is followed, at write time: the folders from the root down to the file are opened one
by one with ``O_NOFOLLOW`` relative to the one above (``openat``-style), missing ones made one
level at a time, the temporary file is created and renamed through the last folder's
descriptor, and the walk is repeated right before the rename, so that a folder swapped for a
link while the file was written is caught. A link (or a file where a folder must be) is refused
with :class:`UnsafeOutput`, one line naming it; nothing is written at the link's target.
POSIX only (``dir_fd``); writers that want a file name get ``/proc/self/fd/N/<temporary>``,
a name resolved through the checked folder's descriptor, where ``/proc`` exists.
"""

from __future__ import annotations

import contextlib
import contextvars
import errno
import functools
import inspect
import os
import secrets
import shutil
import stat
from collections.abc import Callable, Iterator
from pathlib import Path

from ..scene.errors import SceneError


class UnsafeOutput(SceneError):
    """An output folder below the root is a link or not a folder (or changed while a file
    was written): nothing was written there. A :class:`SceneError`, so the CLI prints its one
    line and exits 2, and a sweep records the run as failed."""


_ROOT: contextvars.ContextVar[str | None] = contextvars.ContextVar("taichi_cage_output_root",
                                                                    default=None)
_DIR_FLAGS = os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC | os.O_NOFOLLOW


def _abs(path: str | os.PathLike) -> str:
    return os.path.abspath(os.fspath(path))  # lexical: resolving would follow the links


def _within(root: str, path: str) -> bool:
    return path == root or path.startswith(root.rstrip(os.sep) + os.sep)


def below(target: str | os.PathLike | None, base: str | os.PathLike | None):
    """The root for writes to the folder ``target``: ``base`` where ``target`` lies inside it
    (a run's ``renders`` or ``plots``), else ``target`` itself."""
    if target is None or base is None:
        return target if target is not None else base
    return base if _within(_abs(base), _abs(target)) else target


@contextlib.contextmanager
def output_root(path: str | os.PathLike | None) -> Iterator[Path | None]:
    """Inside the block, every write below ``path`` follows no link below it. A root already
    active that holds ``path`` stays (a sweep's root over its runs' folders); ``None`` changes
    nothing."""
    if path is None:
        yield None
        return
    root = _abs(path)
    active = _ROOT.get()
    if active is not None and _within(active, root):
        yield Path(active)
        return
    token = _ROOT.set(root)
    try:
        yield Path(root)
    finally:
        _ROOT.reset(token)


def writes_below(root_of: Callable[[dict], str | os.PathLike | None]):
    """Decorator: the function's writes go below ``root_of(arguments)`` (its bound arguments,
    defaults applied, by name) as with :func:`output_root`."""

    def decorate(fn):
        sig = inspect.signature(fn)

        @functools.wraps(fn)
        def wrapper(*args, **kwargs):
            bound = sig.bind(*args, **kwargs)
            bound.apply_defaults()
            with output_root(root_of(bound.arguments)):
                return fn(*args, **kwargs)

        return wrapper

    return decorate


def _shown(text: str) -> str:
    return text.replace("\n", "\\n").replace("\r", "\\r")  # the message stays one line


def _refusal(parent_fd: int, name: str, path: str, root: str) -> UnsafeOutput:
    try:
        st = os.lstat(name, dir_fd=parent_fd)
    except OSError:
        st = None
    if st is not None and stat.S_ISLNK(st.st_mode):
        try:
            what = f"a link (to {os.readlink(name, dir_fd=parent_fd)})"
        except OSError:
            what = "a link"
    else:
        what = "not a folder"
    return UnsafeOutput(_shown(f"output folder {path} is {what}: results are not written "
                               f"through links below {root}; remove it or choose another "
                               "output folder"))


def _open_child(fd: int, name: str, create: bool, path: str, root: str) -> int | None:
    """The descriptor of folder ``name`` in folder ``fd``, never through a link; made when
    missing and ``create`` (else None)."""
    for attempt in range(3):
        try:
            return os.open(name, _DIR_FLAGS, dir_fd=fd)
        except FileNotFoundError:
            if not create:
                return None
            if attempt == 2:
                raise
            with contextlib.suppress(FileExistsError):  # made by another run meanwhile
                os.mkdir(name, 0o777, dir_fd=fd)
        except OSError as exc:
            if exc.errno in (errno.ELOOP, errno.ENOTDIR, errno.EMLINK):
                raise _refusal(fd, name, path, root) from None
            raise
    raise AssertionError("unreachable")  # pragma: no cover


def _open_root(root: str, create: bool) -> int | None:
    if create:
        try:
            os.makedirs(root, exist_ok=True)  # the root as the user gave it: links allowed
        except (FileExistsError, NotADirectoryError):
            raise UnsafeOutput(_shown(f"output folder {root} is not a folder")) from None
    try:
        return os.open(root, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    except FileNotFoundError:
        if create:
            raise
        return None
    except NotADirectoryError:
        raise UnsafeOutput(_shown(f"output folder {root} is not a folder")) from None


def _descend(folder: str | os.PathLike, create: bool) -> tuple[int | None, str, list[str]]:
    """Open ``folder`` from its output root down, one component at a time without following
    links (made as needed when ``create``). Returns (descriptor or None where a folder is
    missing and not ``create``, the root, the components below it)."""
    path = _abs(folder)
    active = _ROOT.get()
    root = active if active is not None and _within(active, path) else path
    rel = os.path.relpath(path, root)
    parts = [] if rel == os.curdir else rel.split(os.sep)
    fd = _open_root(root, create)
    here = root
    for name in parts:
        if fd is None:
            break
        here = os.path.join(here, name)
        try:
            child = _open_child(fd, name, create, here, root)
        finally:
            os.close(fd)
        fd = child
    return fd, root, parts


def make_dirs(folder: str | os.PathLike, *, touch: bool = False) -> Path:
    """Make ``folder`` (and the folders above it, up to the output root) without following a
    link below the root; ``touch``: set its modification time to now."""
    fd, _, _ = _descend(folder, create=True)
    try:
        if touch:
            os.utime(fd)
    finally:
        os.close(fd)
    return Path(folder)


def check_dirs(folder: str | os.PathLike) -> None:
    """Refuse (:class:`UnsafeOutput`) a link on the way to ``folder``, as far as it exists;
    makes nothing (a check before a long run of where its later files go)."""
    fd, _, _ = _descend(folder, create=False)
    if fd is not None:
        os.close(fd)


def remove_file(path: str | os.PathLike) -> None:
    """Remove the file ``path`` (if there), never through a link in the folders above it."""
    target = Path(path)
    fd, _, _ = _descend(target.parent, create=False)
    if fd is None:
        return
    try:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(target.name, dir_fd=fd)
    finally:
        os.close(fd)


def _umask_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def _same_folder(fd: int, folder: str) -> bool:
    """Whether the walk from the root to ``folder`` still ends at the folder ``fd`` holds
    (no link swapped in, not moved)."""
    try:
        now, _, _ = _descend(folder, create=False)
    except UnsafeOutput:
        return False
    if now is None:
        return False
    try:
        a, b = os.fstat(fd), os.fstat(now)
    finally:
        os.close(now)
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def _named(fd: int, folder: Path, name: str) -> Path:
    proc = f"/proc/self/fd/{fd}"
    return Path(proc, name) if os.path.isdir(proc) else folder / name


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, root: str | os.PathLike | None = None
                ) -> Iterator[Path]:
    """Yield a fresh temporary path beside ``path``; on a clean exit the file written there is
    synced and renamed to ``path``, on an exception it is removed. For writers that want a file
    name (meshio, matplotlib, PIL); ``write_bytes``/``write_text`` wrap it for in-memory data.
    ``root``: the output root (else the active one, else ``path``'s folder); no link below it
    is followed."""
    target = Path(path)
    with output_root(root):
        fd, _, _ = _descend(target.parent, create=True)
        try:
            for _ in range(100):
                name = f".{target.name}.{secrets.token_hex(4)}.tmp"
                try:
                    os.close(os.open(name, os.O_WRONLY | os.O_CREAT | os.O_EXCL
                                     | os.O_NOFOLLOW | os.O_CLOEXEC, 0o600, dir_fd=fd))
                    break
                except FileExistsError:
                    continue
            else:  # pragma: no cover - 100 collisions of 32 random bits
                raise FileExistsError(f"no free temporary name beside {target}")
            try:
                yield _named(fd, target.parent, name)
                tmp = os.open(name, os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC, dir_fd=fd)
                try:  # the writer may have closed it: sync what is on disk
                    os.fsync(tmp)
                    os.fchmod(tmp, _umask_mode())
                finally:
                    os.close(tmp)
                if not _same_folder(fd, target.parent):
                    raise UnsafeOutput(_shown(
                        f"output folder {_abs(target.parent)} changed (a link or another "
                        f"folder now) while {target.name} was written: it was not written"))
                os.replace(name, target.name, src_dir_fd=fd, dst_dir_fd=fd)
            except BaseException:
                with contextlib.suppress(OSError):
                    os.unlink(name, dir_fd=fd)
                raise
        finally:
            os.close(fd)


def write_bytes(path: str | os.PathLike, data: bytes,
                root: str | os.PathLike | None = None) -> Path:
    """Write ``data`` to ``path`` atomically (see the module notes)."""
    with atomic_path(path, root) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
    return Path(path)


def write_text(path: str | os.PathLike, text: str,
               root: str | os.PathLike | None = None) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return write_bytes(path, text.encode("utf-8"), root)


def write_with(path: str | os.PathLike, writer: Callable[[Path], None],
               root: str | os.PathLike | None = None) -> Path:
    """Call ``writer(tmp_path)`` and move what it wrote to ``path`` atomically."""
    with atomic_path(path, root) as tmp:
        writer(tmp)
    return Path(path)


def copy_file(src: str | os.PathLike, dst: str | os.PathLike,
              root: str | os.PathLike | None = None) -> Path:
    """Copy ``src`` to ``dst`` atomically."""
    return write_with(dst, lambda tmp: shutil.copyfile(src, tmp), root)
