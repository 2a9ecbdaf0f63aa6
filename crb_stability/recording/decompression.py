"""
An MCAP chunk's records, decompressed within the size its header claims and a cap.

Shared by the chunk reader (:mod:`.mcap_chunks`), the check of files ``rosbags`` reads and the
salvage of cut-off files (:mod:`.salvage`): neither ``rosbags`` nor ``mcap`` limits what a chunk
decompresses to.
"""

from ..errors import McapChunkError

#: The chunk compressions read (as rosbags reads them).
COMPRESSIONS = ('', 'zstd', 'lz4')

#: The most a chunk may hold, compressed or not [bytes] (recorders write chunks of 1-4 MiB).
#: A chunk whose header claims more is corrupt, and none is decompressed past what its header
#: claims: a 406 KB file whose chunk inflated to 3 GB had taken the analyser to 3.26 GB.
MAX_CHUNK_BYTES = 256 << 20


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
        try:
            from compression import zstd               # Python 3.14
        except ImportError:
            from backports import zstd                  # before it: as rosbags reads zstd
        records = zstd.ZstdDecompressor().decompress(data, max_length=size + 1)
    else:
        import lz4.frame
        records = lz4.frame.LZ4FrameDecompressor().decompress(data, max_length=size + 1)
    if len(records) != size:
        more = ' or more' if len(records) > size else ''
        raise McapChunkError(f'{where}: {len(records)} bytes{more}, its header says {size}')
    return records
