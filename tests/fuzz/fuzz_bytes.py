"""Byte- and token-level mutation programs (every format): short programs of bit flips,
interesting bytes, 4- and 8-byte integers set to extreme values, insertions, deletions,
duplications, truncation, and for text formats numbers replaced by huge / negative / non-finite
ones and deep nesting."""

from __future__ import annotations

import random
import struct

OPS = ("flip", "byte", "u32", "u64", "insert", "delete", "dup", "truncate", "number", "nest")
_BYTES = (0x00, 0xFF, 0x7F, 0x80, 0x20, 0x0A, 0x5B, 0x7B, 0x22, 0x30)
_U32 = (0, 1, 0x7FFFFFFF, 0xFFFFFFFF, 0x80000000, 0x20202020, 65536)
_U64 = (0, 2**63 - 1, 2**64 - 1, 2**40, 2**32, 1 << 62)
_NUMBERS = (b"1e308", b"-1", b"1e10", b"99999999999999999999", b"NaN", b"-0", b"2e9", b"1e-320")

Program = list[tuple[str, int, int]]


def program(rng: random.Random, steps: int | None = None) -> Program:
    """A program of 1-4 (or ``steps``) operations at random places."""
    k = rng.randint(1, 4) if steps is None else steps
    return [(rng.choice(OPS), rng.randrange(1 << 16), rng.randrange(1 << 16)) for _ in range(k)]


def mutate(seed: bytes, prog: Program) -> bytes:
    """Apply a mutation program to ``seed`` (deterministic)."""
    b = bytearray(seed)
    for op, where, arg in prog:
        n = len(b)
        at = where * n >> 16
        if op == "flip" and n:
            b[at] ^= 1 << (arg % 8)
        elif op == "byte" and n:
            b[at] = _BYTES[arg % len(_BYTES)]
        elif op == "u32" and n >= 4:
            at = min(at, n - 4)
            b[at : at + 4] = struct.pack("<I", _U32[arg % len(_U32)])
        elif op == "u64" and n >= 8:
            at = min(at, n - 8)
            b[at : at + 8] = struct.pack("<Q", _U64[arg % len(_U64)])
        elif op == "insert":
            b[at:at] = bytes([_BYTES[arg % len(_BYTES)]]) * (1 + arg % 64)
        elif op == "delete" and n:
            del b[at : at + 1 + arg % 256]
        elif op == "dup" and n:
            piece = b[at : at + 1 + arg % 512]
            b[at:at] = piece
        elif op == "truncate":
            del b[at:]
        elif op == "number":
            # replace the next run of digits with an extreme number (text formats)
            i = next((j for j in range(at, min(n, at + 4096)) if 48 <= b[j] <= 57), None)
            if i is not None:
                j = i
                while j < n and (48 <= b[j] <= 57 or b[j] == 46):
                    j += 1
                b[i:j] = _NUMBERS[arg % len(_NUMBERS)]
        elif op == "nest":
            depth = 100 + arg % 20_000
            b[at:at] = b"[" * depth
    return bytes(b)
