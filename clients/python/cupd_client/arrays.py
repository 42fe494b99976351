"""Decoding ``shot.data`` results: base64 ``.npy`` (format 1.0–3.0, C order) and PNG (grey,
grey+alpha, RGB, RGBA; 8 or 16 bit; not interlaced).

With numpy installed the arrays come back as ``numpy.ndarray``; without it as ``Array``, a
small row-major container on the standard library's ``array`` module, so that a script on a
bare Python can still read the numbers.

The payload comes from the server, so neither decoder takes its header's word for how much
memory to use: a PNG inflates to at most the size its IHDR declares (and at most ``limit``,
DECODED_LIMIT by default), and a ``.npy`` must hold the data its header declares before
anything is allocated for it.
"""

import array
import ast
import base64
import struct
import sys
import zlib
from dataclasses import dataclass
from typing import Any, Dict, List, Sequence, Tuple, Union

try:  # optional: faster and what most scripts want
    import numpy as _np
except ImportError:  # pragma: no cover - depends on the machine
    _np = None

# The most bytes a PNG may inflate to: the largest reply the connection takes
# (transport.DEFAULT_REPLY_LIMIT), far beyond a shot's pictures (a few MB), and so the most
# memory that a small PNG of zeros from a hostile server can make the client fill.
DECODED_LIMIT = 256 * 1024 * 1024

# .npy dtype descr → (array typecode, bytes per element, numpy-style name).
_NPY_TYPES = {
    "u1": ("B", 1, "uint8"), "i1": ("b", 1, "int8"),
    "u2": ("H", 2, "uint16"), "i2": ("h", 2, "int16"),
    "u4": ("I", 4, "uint32"), "i4": ("i", 4, "int32"),
    "u8": ("Q", 8, "uint64"), "i8": ("q", 8, "int64"),
    "f4": ("f", 4, "float32"), "f8": ("d", 8, "float64"),
}


@dataclass
class Array:
    """A row-major array without numpy: ``values`` is flat, ``shape`` its dimensions."""

    shape: Tuple[int, ...]
    dtype: str
    values: "array.array[Any]"

    def __getitem__(self, index: Union[int, Sequence[int]]) -> Any:
        index = (index,) if isinstance(index, int) else tuple(index)
        if len(index) != len(self.shape):
            raise IndexError(f"Array of shape {self.shape} takes {len(self.shape)} indices, got {len(index)}")
        flat = 0
        for i, n in zip(index, self.shape):
            if not -n <= i < n:
                raise IndexError(f"index {index} out of range for shape {self.shape}")
            flat = flat * n + (i % n)
        return self.values[flat]

    def tolist(self) -> Any:
        def nest(offset: int, dims: Tuple[int, ...]) -> Any:
            if not dims:
                return self.values[offset]
            step = 1
            for d in dims[1:]:
                step *= d
            return [nest(offset + k * step, dims[1:]) for k in range(dims[0])]
        return nest(0, self.shape)


def decode_npy(data: bytes) -> Any:
    """``.npy`` bytes → numpy array (numpy installed) or Array."""
    if _np is not None:
        import io
        _npy_header(data)  # numpy would allocate what the header says before reading the data
        return _np.load(io.BytesIO(data), allow_pickle=False)
    return _decode_npy_plain(data)


def _npy_header(data: bytes) -> Tuple[str, str, Tuple[int, ...], bytes]:
    """(byte order, dtype kind, shape, body) of ``.npy`` bytes, once the body is known to hold
    what the header declares."""
    if data[:6] != b"\x93NUMPY":
        raise ValueError("not .npy data: the magic string \\x93NUMPY is missing")
    if len(data) < 10:
        raise ValueError(".npy data ends inside its header")
    major = data[6]
    if major == 1:
        (header_len,), start = struct.unpack("<H", data[8:10]), 10
    elif major in (2, 3) and len(data) >= 12:
        (header_len,), start = struct.unpack("<I", data[8:12]), 12
    else:
        raise ValueError(f"unsupported .npy format version {major}")
    try:
        header = ast.literal_eval(data[start:start + min(header_len, 65536)].decode("latin1"))
        descr, shape = header["descr"], tuple(header["shape"])
    except (ValueError, SyntaxError, TypeError, KeyError, MemoryError, RecursionError) as e:
        raise ValueError(f"unreadable .npy header: {e}") from e
    if not isinstance(descr, str) or not descr or not all(type(d) is int and d >= 0 for d in shape):
        raise ValueError(f"unreadable .npy header: descr {descr!r}, shape {shape!r}")
    if header.get("fortran_order"):
        raise ValueError(".npy in Fortran order is not supported")
    order, kind = descr[0], descr[1:]
    if kind not in _NPY_TYPES or order not in "<>|=":
        raise ValueError(f"unsupported .npy dtype {descr!r}")
    _, size, name = _NPY_TYPES[kind]
    count = 1
    for d in shape:
        count *= d
    body = data[start + header_len:]
    if len(body) < count * size:
        raise ValueError(f".npy data holds {len(body)} bytes, shape {shape} of {name} needs {count * size}")
    return order, kind, shape, body


def _decode_npy_plain(data: bytes) -> Array:
    order, kind, shape, body = _npy_header(data)
    code, size, name = _NPY_TYPES[kind]
    count = 1
    for d in shape:
        count *= d
    values = array.array(code)
    if values.itemsize != size:
        raise ValueError(f"this platform's array typecode {code!r} is not {size} bytes")
    values.frombytes(body[:count * size])
    if size > 1 and (order == "<") != (sys.byteorder == "little") and order != "=":
        values.byteswap()
    return Array(shape, name, values)


@dataclass
class PngImage:
    """A decoded PNG: ``values`` flat, row-major, ``channels`` per pixel."""

    width: int
    height: int
    channels: int
    bit_depth: int
    values: "array.array[int]"

    @property
    def shape(self) -> Tuple[int, ...]:
        return (self.height, self.width) if self.channels == 1 else (self.height, self.width, self.channels)

    def to_numpy(self) -> Any:
        if _np is None:
            raise ImportError("PngImage.to_numpy needs numpy (Debian: apt install python3-numpy)")
        dtype = _np.uint16 if self.bit_depth == 16 else _np.uint8
        return _np.frombuffer(self.values.tobytes(), dtype=dtype).reshape(self.shape).copy()


_PNG_CHANNELS = {0: 1, 2: 3, 4: 2, 6: 4}


def decode_png(data: bytes, limit: int = DECODED_LIMIT) -> PngImage:
    """PNG bytes → PngImage (standard library only). The image data inflates to exactly what
    the IHDR declares; more, or a declared size over ``limit`` bytes, is a ValueError before
    the excess is inflated."""
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("not PNG data: the PNG signature is missing")
    pos, idat, ihdr = 8, [], None
    while pos + 8 <= len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if zlib.crc32(kind + body) != struct.unpack(">I", data[pos + 8 + length:pos + 12 + length])[0]:
            raise ValueError(f"PNG chunk {kind!r} fails its CRC")
        if kind == b"IHDR":
            ihdr = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
        pos += 12 + length
    if ihdr is None:
        raise ValueError("PNG without IHDR")
    width, height, depth, colour, _, _, interlace = ihdr
    if colour not in _PNG_CHANNELS or depth not in (8, 16) or interlace:
        raise ValueError(f"unsupported PNG: colour type {colour}, bit depth {depth}, interlace {interlace} "
                         "(supported: grey/RGB with or without alpha, 8 or 16 bit, not interlaced)")
    channels = _PNG_CHANNELS[colour]
    bpp = channels * depth // 8
    stride = width * bpp
    expected = height * (stride + 1)  # each row: its filter byte, then the samples
    if width == 0 or height == 0:
        raise ValueError(f"PNG of {width}x{height} pixels: a PNG has at least one")
    if expected > limit:
        raise ValueError(f"PNG of {width}x{height}, {channels} channel(s) of {depth} bit, declares "
                         f"{expected} bytes of image data: beyond the client's limit of {limit}")
    inflater = zlib.decompressobj()
    try:
        raw = inflater.decompress(b"".join(idat), expected)  # never more than expected
        # One byte more, if there is one, tells a bomb from the end of the stream.
        excess = len(raw) == expected and bool(inflater.decompress(inflater.unconsumed_tail, 1))
    except zlib.error as e:
        raise ValueError(f"PNG image data does not inflate: {e}") from e
    if excess:
        raise ValueError(f"PNG image data inflates beyond the {expected} bytes its header declares "
                         f"({width}x{height}, {channels} channel(s) of {depth} bit)")
    if len(raw) != expected:
        raise ValueError(f"PNG data holds {len(raw)} bytes, {height} rows of {stride + 1} expected")
    out = bytearray(height * stride)
    previous = bytearray(stride)
    for row in range(height):
        f = raw[row * (stride + 1)]
        line = bytearray(raw[row * (stride + 1) + 1:(row + 1) * (stride + 1)])
        _unfilter(f, line, previous, bpp)
        out[row * stride:(row + 1) * stride] = line
        previous = line
    values = array.array("H" if depth == 16 else "B")
    values.frombytes(bytes(out))
    if depth == 16 and sys.byteorder == "little":
        values.byteswap()  # PNG samples are big-endian
    return PngImage(width, height, channels, depth, values)


def _unfilter(kind: int, line: bytearray, prev: bytearray, bpp: int) -> None:
    n = len(line)
    if kind == 0:
        return
    if kind == 1:
        for i in range(bpp, n):
            line[i] = (line[i] + line[i - bpp]) & 0xFF
    elif kind == 2:
        for i in range(n):
            line[i] = (line[i] + prev[i]) & 0xFF
    elif kind == 3:
        for i in range(n):
            left = line[i - bpp] if i >= bpp else 0
            line[i] = (line[i] + ((left + prev[i]) >> 1)) & 0xFF
    elif kind == 4:
        for i in range(n):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            p = a + b - c
            pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
            pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
            line[i] = (line[i] + pred) & 0xFF
    else:
        raise ValueError(f"PNG row filter {kind} is not one of 0..4")


def decode_shot_data(result: Dict[str, Any]) -> Any:
    """A ``shot.data`` result → the array (npy) or the image (png, as PngImage)."""
    if result.get("encoding", "base64") != "base64":
        raise ValueError(f"shot.data encoding {result.get('encoding')!r}: only base64 is known")
    payload = base64.b64decode(result["data"], validate=True)
    fmt = result.get("format") or ("png" if payload[:4] == b"\x89PNG" else "npy")
    if fmt == "png":
        return decode_png(payload)
    if fmt == "npy":
        decoded = decode_npy(payload)
        shape: List[int] = list(result.get("shape") or [])
        if shape and list(decoded.shape) != shape:
            raise ValueError(f"shot.data says shape {shape}, the .npy holds {list(decoded.shape)}")
        return decoded
    raise ValueError(f"shot.data format {fmt!r}: expected npy or png")


def shot_data_bytes(result: Dict[str, Any]) -> bytes:
    """The payload as it is (e.g. to write a PNG to a file)."""
    return base64.b64decode(result["data"], validate=True)
