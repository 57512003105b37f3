"""The chunk compressions of the container fuzzers (ROS 1 bags: bz2, lz4; MCAP: zstd, lz4):
one codec table for :mod:`fuzz_bag` and :mod:`fuzz_mcap`, so that a mutated file's chunks are
packed as the readers expect."""

from __future__ import annotations

import bz2


def decompress(name: str, data: bytes, usize: int | None = None) -> bytes:
    """``data`` unpacked with the compression ``name`` (unknown or ``none``: as it is);
    ``usize``: the uncompressed size, a bound for zstd."""
    if name == "bz2":
        return bz2.decompress(data)
    if name == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=usize or 0)
    if name == "lz4":
        import lz4.frame

        return bytes(lz4.frame.decompress(data))
    return data


def compress(name: str, data: bytes) -> bytes:
    """``data`` packed with the compression ``name`` at a fast level (unknown or ``none``: as
    it is)."""
    if name == "bz2":
        return bz2.compress(data, 1)
    if name == "zstd":
        import zstandard

        return zstandard.ZstdCompressor(level=1).compress(data)
    if name == "lz4":
        import lz4.frame

        return bytes(lz4.frame.compress(data))
    return data
