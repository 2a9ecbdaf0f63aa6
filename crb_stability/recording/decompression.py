"""
An MCAP chunk's records, decompressed within the size its header claims and a cap.

Shared by the chunk reader (:mod:`.mcap_chunks`), the check of files ``rosbags`` reads and the
salvage of cut-off files (:mod:`.salvage`): neither ``rosbags`` nor ``mcap`` limits what a chunk
decompresses to. A storage file compressed whole (rosbag2's ``--compression-mode file``, a
``.mcap.zstd`` split of a recording that was cut off) is decompressed to a file within a cap
(:func:`decompress_file`).
"""

import functools

from ..errors import AnalysisError, McapChunkError

#: The chunk compressions read (as rosbags reads them).
COMPRESSIONS = ('', 'zstd', 'lz4')

#: The most a chunk may hold, compressed or not [bytes] (recorders write chunks of 1-4 MiB).
#: A chunk whose header claims more is corrupt, and none is decompressed past what its header
#: claims: a 406 KB file whose chunk inflated to 3 GB had taken the analyser to 3.26 GB.
MAX_CHUNK_BYTES = 256 << 20
#: The most a storage file compressed whole may decompress to [bytes]: rosbag2 splits at a
#: configured size (``--max-bag-size``), commonly 1-8 GiB uncompressed.
MAX_FILE_BYTES = 32 << 30
#: Decompressed bytes written per step [bytes].
_STEP_BYTES = 16 << 20
#: The first bytes of a zstd frame (a CDR message starts with its encapsulation, 0x00 first).
ZSTD_MAGIC = b'\x28\xb5\x2f\xfd'


def expanded(messages):
    """
    Yield ``(connection, receive time [ns], raw)`` with each zstd frame decompressed.

    rosbag2's ``--compression-mode message`` compresses each message with zstd and says so
    in ``metadata.yaml`` only: a bare ``.db3`` (or a folder without its metadata) gives
    ``rosbags`` no word of it, and every message was counted ``rejected_malformed``. A frame
    is decompressed to at most :data:`MAX_CHUNK_BYTES` (past it, :class:`AnalysisError`: a
    bomb); one that is no whole zstd frame is passed on as read (the decoder counts it
    malformed).
    """
    for connection, when, raw in messages:
        if raw[:4] == ZSTD_MAGIC:
            raw = _message(raw)
        yield connection, when, raw


def _message(raw):
    """Return a zstd-compressed message decompressed, or ``raw`` where it is no frame."""
    zstd = _zstd()
    decompressor = zstd.ZstdDecompressor()
    try:
        data = decompressor.decompress(raw, max_length=MAX_CHUNK_BYTES + 1)
    except zstd.ZstdError:
        return raw
    if len(data) > MAX_CHUNK_BYTES:
        raise AnalysisError(f'corrupt recording (a message decompresses to more than the '
                            f'{MAX_CHUNK_BYTES} bytes a message may hold)')
    return data if decompressor.eof else raw


def decompress_chunk(data, compression, size, where):
    """
    Return a chunk's records: ``data`` decompressed to exactly ``size`` bytes, or raise.

    :class:`McapChunkError` (naming ``where``) for a size above :data:`MAX_CHUNK_BYTES`, checked
    before decompressing, or records that are not the size the header claims (decompression
    stops one byte past it).
    """
    if size > MAX_CHUNK_BYTES or len(data) > MAX_CHUNK_BYTES:
        raise McapChunkError(f'{where}: claims {max(size, len(data))} bytes, more than the '
                             f'{MAX_CHUNK_BYTES} a chunk may hold')
    if compression == '':
        records = bytes(data)
    elif compression == 'zstd':
        records = _zstd().ZstdDecompressor().decompress(data, max_length=size + 1)
    elif compression == 'bz2':                      # ROS 1 bags
        import bz2
        records = bz2.BZ2Decompressor().decompress(data, max_length=size + 1)
    else:
        import lz4.frame
        records = lz4.frame.LZ4FrameDecompressor().decompress(data, max_length=size + 1)
    if len(records) != size:
        more = ' or more' if len(records) > size else ''
        raise McapChunkError(f'{where}: {len(records)} bytes{more}, its header says {size}')
    return records


@functools.lru_cache(maxsize=1)
def _zstd():
    # Once: a failed import is not cached by Python, and searched the path again per message
    # (60 000 messages: 18.8 s of a 29 s analysis).
    try:
        from compression import zstd                   # Python 3.14
    except ImportError:
        from backports import zstd                      # before it: as rosbags reads zstd
    return zstd


def decompress_file(source, target, where, cap=None):
    """
    Decompress the zstd file ``source`` into the open binary file ``target``; return its size.

    At most ``cap`` bytes (None: :data:`MAX_FILE_BYTES`; :class:`McapChunkError` naming
    ``where`` past it, nothing more written); a file cut off inside its frame gives what came
    before the cut.
    """
    cap = MAX_FILE_BYTES if cap is None else cap
    decompressor = _zstd().ZstdDecompressor()
    written = 0
    with open(source, 'rb') as f:
        while not decompressor.eof:
            block = f.read(_STEP_BYTES) if decompressor.needs_input else b''
            if decompressor.needs_input and not block:
                break                                   # cut off inside the frame
            out = decompressor.decompress(block, max_length=_STEP_BYTES)
            written += len(out)
            if written > cap:
                raise McapChunkError(f'{where}: decompresses to more than the {cap} bytes a '
                                     'storage file may hold')
            target.write(out)
    return written


#: ROS 1 chunk compressions and their names here.
ROS1_COMPRESSIONS = {'none': '', 'bz2': 'bz2', 'lz4': 'lz4'}


def bound_ros1_chunks(readers):
    """
    Make each chunk of open ROS 1 bag ``readers`` (rosbags') decompress within its claim.

    rosbags decompresses a ROS 1 chunk (bz2, lz4) without a limit. Each chunk record's header
    says its decompressed ``size``: one above :data:`MAX_CHUNK_BYTES` is refused here, before
    anything is read (:class:`McapChunkError`), and the reader's decompressor is replaced by
    :func:`decompress_chunk` within that size (a chunk that inflates past its claim is refused
    when read).
    """
    from rosbags.rosbag1.reader import Chunk, Header, RecordType
    for reader in readers:
        for position, chunk in list(reader.chunks.items()):
            reader.bio.seek(position)
            header = Header.read(reader.bio, RecordType.CHUNK)
            size = header.get_uint32('size')
            # (rosbags refused any other compression when it opened the bag.)
            compression = ROS1_COMPRESSIONS[header.get_string('compression')]
            where = f'{reader.path}: the chunk at byte {position}'
            if size > MAX_CHUNK_BYTES or chunk.datasize > MAX_CHUNK_BYTES:
                raise McapChunkError(f'{where} claims {max(size, chunk.datasize)} bytes, more '
                                     f'than the {MAX_CHUNK_BYTES} a chunk may hold')

            def bounded(data, compression=compression, size=size, where=where):
                return decompress_chunk(data, compression, size, where)
            reader.chunks[position] = Chunk(chunk.datasize, chunk.datapos, bounded)
