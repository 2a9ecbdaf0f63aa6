"""
Output targets: a command line never deletes or overwrites what it did not write.

Every path a tool writes (``--out``'s files, ``--write-bag``, ``--calibrate``, ``--identify``,
``python -m crb_stability.recording OUT``) goes through this module:

- **Claimed before any work**: an existing target is replaced only when it is the tool's own
  earlier output, recognised by a mark the tool writes into it (``is_own``); anything else at
  that path is refused in one line (:class:`~crb_stability.errors.OutputError`), unless
  ``force``. ``force`` replaces only the files the tool writes, never a folder with what else
  is in it, and never a folder with a file.
- **Written aside, then renamed**: each file is written under a fresh name in its own folder
  (``O_CREAT | O_EXCL | O_NOFOLLOW``: never through a symlink, never over a file) and renamed
  to its name with ``os.replace`` (atomic; a symlink at the name is replaced, not followed).
  A bag is written whole in a fresh folder beside it, then moved in the same way.
- **Apart from the inputs** (:func:`check_apart`): no output is an input (through symlinks
  too), lies inside a recording's folder, or is a folder that holds an input; no two outputs
  are one path.

No rclpy, numpy or rosbags import here.
"""

import os
from pathlib import Path
import secrets
import shutil
import stat

from .errors import OutputError

__all__ = ['BagTarget', 'ReplacingFile', 'check_apart', 'claim_file', 'claim_folder',
           'read_capped', 'save_figure', 'write_text']

#: The most of a file read to recognise it as the tool's own output [bytes]: a mark is near
#: the start, and a planted file of any size costs no more than this.
MARK_READ_LIMIT = 1 << 20


def _real(path):
    return os.path.realpath(os.fspath(path))


def _inside(path, folder):
    """Whether real path ``path`` is ``folder`` or lies under it (both real)."""
    return path == folder or path.startswith(folder.rstrip(os.sep) + os.sep)


def check_apart(inputs, outputs):
    """
    Raise OutputError unless every output is apart from the inputs and from the others.

    Parameters
    ----------
    inputs : sequence of (str, path-like)
        ``(what, path)`` of everything read: recordings (files or folders), parameters files.
    outputs : sequence of (str, path-like, bool)
        ``(option, path, whole)``: ``whole`` for a target replaced as one thing (a bag
        folder), which may then hold nothing else the command names.

    """
    folders = [(what, _real(path)) for what, path in inputs if os.path.isdir(path)]
    read = [(what, _real(path)) for what, path in inputs]
    written = [(option, _real(path), whole) for option, path, whole in outputs]
    for k, (option, path, whole) in enumerate(written):
        for what, source in read:
            if path == source:
                raise OutputError(option, f'is {what} {source}: an output is never an input')
            if whole and _inside(source, path):
                raise OutputError(option, f'holds {what} {source}: an output is never an input')
        for what, folder in folders:
            if _inside(path, folder):
                raise OutputError(option, f'lies inside {what} {folder}: a recording is '
                                  'never written into')
        for other, other_path, other_whole in written[:k]:
            if path == other_path or (whole and _inside(other_path, path)) or (
                    other_whole and _inside(path, other_path)):
                raise OutputError(option, f'is also {other} {other_path}: each output needs '
                                  'a path of its own')


def read_capped(path, limit=MARK_READ_LIMIT):
    """Return the first ``limit`` bytes of a regular file (not a symlink), or None."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError:
        return None
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        return None
    with os.fdopen(fd, 'rb') as stream:
        return stream.read(limit)


def _describe(path):
    if os.path.islink(path):
        return 'a symlink'
    if os.path.isdir(path):
        return 'a folder'
    return 'a file' if os.path.isfile(path) else 'something else'


def claim_file(option, path, is_own, force=False, tool='this tool'):
    """
    Claim ``path`` for a file: raise OutputError unless it is free or may be replaced.

    Free: nothing there. Replaced: a regular file that ``is_own(path)``, or with ``force``
    anything but a folder (a symlink is replaced, not followed).
    """
    if not os.path.lexists(path):
        return
    if os.path.isdir(path) and not os.path.islink(path):
        raise OutputError(option, f'{path} is a folder: nothing was written (a file is '
                          'written there)')
    if force or (os.path.isfile(path) and not os.path.islink(path) and is_own(path)):
        return
    raise OutputError(option, f'{path} exists and is {_describe(path)} {tool} did not write: '
                      'nothing was written (--force replaces it)')


def claim_folder(option, folder, names, is_own, force=False, tool='this tool'):
    """
    Claim ``folder`` for the files ``names``; return whether it holds the tool's own output.

    The folder may hold anything else, which is kept. Each name must be free, or a regular
    file of the tool's own earlier output (``is_own(folder)``), or anything but a folder with
    ``force``. A folder that does not exist yet is free (False).
    """
    if os.path.lexists(folder) and not os.path.isdir(folder):
        raise OutputError(option, f'{folder} is {_describe(folder)}, not a folder: nothing was '
                          'written')
    if not os.path.isdir(folder):
        return False
    own = bool(is_own(folder))
    for name in names:
        path = os.path.join(folder, name)
        if not os.path.lexists(path):
            continue
        if os.path.isdir(path) and not os.path.islink(path):
            raise OutputError(option, f'{path} is a folder: nothing was written')
        regular = os.path.isfile(path) and not os.path.islink(path)
        if not (force or (own and regular)):
            raise OutputError(option, f'{path} exists and is {_describe(path)} {tool} did not '
                              'write: nothing was written (--force replaces it)')
    return own


class ReplacingFile:
    """
    A file written under a fresh name beside ``path``, renamed to ``path`` by :meth:`commit`.

    ``stream`` is open for writing (text, UTF-8, no newline translation; ``binary`` for
    bytes). :meth:`discard` removes it; as a context manager, it commits unless the block
    raises.
    """

    def __init__(self, path, binary=False):
        self.path = Path(path)
        while True:
            self.temporary = self.path.with_name(f'.{self.path.name}.{secrets.token_hex(4)}.tmp')
            try:
                fd = os.open(self.temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW,
                             0o666)
                break
            except FileExistsError:
                continue                # another name taken by chance: draw again
        self.stream = os.fdopen(fd, 'wb') if binary else os.fdopen(
            fd, 'w', encoding='utf-8', newline='')

    def commit(self):
        """Close and rename onto ``path`` (atomic; a symlink there is replaced)."""
        self.stream.close()
        os.replace(self.temporary, self.path)

    def discard(self):
        """Close and remove the temporary file."""
        self.stream.close()
        self.temporary.unlink(missing_ok=True)

    def __enter__(self):
        return self.stream

    def __exit__(self, kind, value, traceback):
        if kind is None:
            self.commit()
        else:
            self.discard()


def write_text(path, text):
    """Write ``text`` (UTF-8) to ``path`` through a :class:`ReplacingFile`."""
    with ReplacingFile(path) as stream:
        stream.write(text)


def save_figure(figure, path, dpi=90):
    """Save a matplotlib figure as PNG to ``path`` through a :class:`ReplacingFile`."""
    with ReplacingFile(path, binary=True) as stream:
        figure.savefig(stream, format='png', dpi=dpi)


class BagTarget:
    """
    A bag (rosbag2 folder, or ROS 1 file) claimed at ``path``, written aside, then moved in.

    ``is_own(path)`` recognises the tool's own earlier bag there. Write the bag at
    :attr:`temporary` (a path in a fresh folder beside ``path``, named as ``path`` is, so that
    rosbag2 names its storage file after it), then :meth:`commit` or :meth:`discard`.
    """

    def __init__(self, option, path, is_own, force=False, folder=True, tool='this tool'):
        path = Path(os.path.abspath(path))            # '.', '..' and 'x/' named as folders
        if not path.name:
            raise OutputError(option, f'{path} names no file or folder')
        self.option, self.path, self.folder = option, path, folder
        #: whether ``path`` holds the tool's own earlier bag (replaced as a whole)
        self.own = False
        if os.path.lexists(path):
            self._claim(is_own, force, tool)
        self._aside = None

    def _claim(self, is_own, force, tool):
        path, link = self.path, os.path.islink(self.path)
        is_folder = os.path.isdir(path) and not link
        if is_folder and not self.folder:
            raise OutputError(self.option, f'{path} is a folder: nothing was written (a bag '
                              'file is written there)')
        self.own = is_folder == self.folder and not link and bool(is_own(path))
        if not (force or self.own):
            raise OutputError(self.option, f'{path} exists and is {_describe(path)} {tool} did '
                              'not write: nothing was written (--force replaces it)')

    @property
    def temporary(self):
        """Where to write the bag: made on first use, beside :attr:`path`."""
        if self._aside is None:
            while True:
                aside = self.path.with_name(f'.{self.path.name}.{secrets.token_hex(4)}.tmp')
                try:
                    aside.mkdir()
                    break
                except FileExistsError:
                    continue
            self._aside = aside
        return self._aside / self.path.name

    def commit(self):
        """Move the bag written at :attr:`temporary` to :attr:`path`."""
        written, path = self.temporary, self.path
        if self.folder and os.path.isdir(path) and not os.path.islink(path):
            # Our earlier bag, or (--force) a folder of the user's: only the bag's files are
            # replaced, the storage file before metadata.yaml, which names it.
            names = sorted((p.name for p in written.iterdir()), key=lambda n: n == 'metadata.yaml')
            for name in names:
                os.replace(written / name, path / name)
            if self.own:                              # our earlier bag's other files (storage)
                for entry in path.iterdir():
                    if entry.name not in names and entry.is_file() and not entry.is_symlink():
                        entry.unlink()
        elif self.folder and os.path.lexists(path):
            os.unlink(path)                           # a file or symlink, with --force
            os.rename(written, path)
        else:
            os.replace(written, path)
        self.discard()

    def discard(self):
        """Remove what was written aside (nothing else)."""
        if self._aside is not None:
            shutil.rmtree(self._aside, ignore_errors=True)
            self._aside = None
