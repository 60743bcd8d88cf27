"""Tracing a side photo of a bike: where the photo lies in bike coordinates, and its ``[photo]`` table.

Pure numbers and file reading, no viser.  A photo's pixel ``(u, v)`` (``u``
to the right, ``v`` down, from the image's top-left corner) is at bike
coordinates ``x = offset_x + scale * u``, ``y = offset_y - scale * v`` (mm):
``scale`` is mm per pixel and ``offset`` is where the image's top-left corner
lies.  ``(u, v)`` are pixels of the image *as shown*: the file's pixels
mirrored left to right when ``mirror`` is true, then turned ``turns``
quarter turns counter-clockwise.  The photo is otherwise assumed level; a
traced bike is levelled afterwards (see :mod:`linkage.levelling`).

Every key of the bike file's ``[photo]`` table is read and written here::

    [photo]
    file = "my_bike.jpg"       # relative to the bike file's folder
    scale = 0.8123             # mm per pixel
    offset = [-812.0, 905.5]   # mm: the shown image's top-left corner (before angle)
    mirror = 0                 # optional: 1 when shown mirrored left to right (a photo of the other side)
    turns = 0                  # optional: quarter turns counter-clockwise, 0 to 3
    opacity = 0.6              # optional: how opaque it is drawn, 0.1 to 1
    angle = 1.25               # optional: the placement turned about the BB (deg; levelling a traced bike)
"""

from __future__ import annotations

import math
import struct
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import BikeFileError, UsageError
from ..fileio import read_bytes

__all__ = ["Photo", "read_photo", "check_photo", "photo_from_table", "photo_table", "scale_from_points", "TABLE",
           "MAX_PIXELS", "MAX_PHOTO_BYTES"]

#: The bike-file table that holds a traced photo.
TABLE = "photo"
#: Largest photo read (pixels): about 50 megapixels.
MAX_PIXELS = 50_000_000


@dataclass(frozen=True)
class Photo:
    """A photo placed in the bike's plane.

    Attributes
    ----------
    file : Path
        The image file (PNG or JPEG), absolute.
    pixels : ndarray, shape (h, w, 3), uint8
        Its RGB pixels.
    scale : float
        mm per pixel.
    offset : ndarray, shape (2,)
        Bike coordinates (mm) of the image's top-left corner (before :attr:`angle`).
    mirror, turns : bool, int
        The shown image: the file's mirrored left to right, then turned ``turns`` quarter turns.
    opacity : float
        How opaque it is drawn (0.1 to 1).
    angle : float
        The whole placement turned by this angle (deg, counter-clockwise) about the BB: a traced
        bike levelled after tracing turns its photo with it.
    """

    file: Path
    pixels: np.ndarray
    scale: float
    offset: np.ndarray
    mirror: bool = False
    turns: int = 0
    opacity: float = 0.6
    angle: float = 0.0

    def _turn(self, xy, sign: float = 1.0) -> np.ndarray:
        """``xy`` (..., 2) turned by ``sign`` times :attr:`angle` (deg) about the BB (the origin)."""
        a = math.radians(sign * self.angle)
        c, s = math.cos(a), math.sin(a)
        xy = np.asarray(xy, dtype=float)
        return np.stack([c * xy[..., 0] - s * xy[..., 1], s * xy[..., 0] + c * xy[..., 1]], -1)

    @property
    def shown(self) -> np.ndarray:
        """The image as shown (h', w', 3) uint8: :attr:`pixels` mirrored, then turned (row 0 at the top)."""
        img = self.pixels[:, ::-1] if self.mirror else self.pixels
        return np.rot90(img, self.turns % 4)

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) in pixels of the image as shown."""
        h, w = self.pixels.shape[:2]
        return (w, h) if self.turns % 2 == 0 else (h, w)

    def transformed(self, *, mirror: bool | None = None, turns: int | None = None,
                    opacity: float | None = None) -> "Photo":
        """The photo mirrored / turned / drawn at another opacity, its centre staying where it is."""
        centre = self._turn(self.centre(), -1.0)
        out = replace(self, mirror=self.mirror if mirror is None else bool(mirror),
                      turns=self.turns if turns is None else int(turns) % 4,
                      opacity=self.opacity if opacity is None else float(np.clip(opacity, 0.1, 1.0)))
        w, h = out.size
        return replace(out, offset=np.array([centre[0] - out.scale * w / 2.0, centre[1] + out.scale * h / 2.0]))

    def to_mm(self, uv) -> np.ndarray:
        """Bike coordinates (mm) of pixel positions ``uv`` (..., 2)."""
        uv = np.asarray(uv, dtype=float)
        flat = np.stack([self.offset[0] + self.scale * uv[..., 0], self.offset[1] - self.scale * uv[..., 1]], -1)
        return self._turn(flat) if self.angle else flat

    def to_px(self, xy) -> np.ndarray:
        """Pixel positions of bike coordinates ``xy`` (..., 2) mm."""
        xy = self._turn(xy, -1.0) if self.angle else np.asarray(xy, dtype=float)
        return np.stack([(xy[..., 0] - self.offset[0]) / self.scale, (self.offset[1] - xy[..., 1]) / self.scale], -1)

    def centre(self) -> np.ndarray:
        """Bike coordinates (mm) of the image's centre."""
        w, h = self.size
        return self.to_mm([w / 2.0, h / 2.0])

    def rescaled(self, scale: float, *, keep_px) -> "Photo":
        """The photo at ``scale`` mm/px, with pixel ``keep_px`` staying where it is."""
        scale = _positive(scale, "photo scale")
        fixed = self._turn(self.to_mm(keep_px), -1.0)
        uv = np.asarray(keep_px, dtype=float)
        return replace(self, scale=scale, offset=np.array([fixed[0] - scale * uv[0], fixed[1] + scale * uv[1]]))

    def moved(self, px, to_mm) -> "Photo":
        """The photo shifted so that pixel ``px`` lies at ``to_mm`` (for example the BB at the origin)."""
        delta = np.asarray(to_mm, dtype=float) - self.to_mm(px)
        return replace(self, offset=self.offset + self._turn(delta, -1.0))

    def turned(self, angle_deg: float) -> "Photo":
        """The photo turned by ``angle_deg`` (counter-clockwise) about the BB, with a bike turned so."""
        return replace(self, angle=float(self.angle + angle_deg))


def _positive(value, what: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise UsageError(f"{what} must be a number, not {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise UsageError(f"{what} must be a positive number, not {value!r}")
    return v


def scale_from_points(p1_px, p2_px, distance_mm: float) -> float:
    """mm per pixel from two pixel positions ``distance_mm`` apart (two axle centres, or across a rim)."""
    distance_mm = _positive(distance_mm, "the typed distance")
    d = float(np.hypot(*(np.asarray(p2_px, float) - np.asarray(p1_px, float))))
    if not d > 0:
        raise UsageError("the two points are the same pixel: click two different points")
    return distance_mm / d


#: Largest photo file read (bytes).
MAX_PHOTO_BYTES = 200 << 20
_PNG = b"\x89PNG\r\n\x1a\n"
#: JPEG start-of-frame markers (they carry the image size); C4, C8 and CC are other segments.
_SOF = frozenset(range(0xC0, 0xD0)) - {0xC4, 0xC8, 0xCC}


def _header_size(head: bytes):
    """(format, width, height) from the first bytes of a PNG or JPEG file, or None when it is neither."""
    if head.startswith(_PNG) and len(head) >= 24 and head[12:16] == b"IHDR":
        w, h = struct.unpack(">II", head[16:24])
        return "PNG", int(w), int(h)
    if head.startswith(b"\xff\xd8"):
        k = 2
        while k + 4 <= len(head):
            if head[k] != 0xFF:
                return "JPEG", None, None  # not a marker where one must be: leave it to the decoder
            marker = head[k + 1]
            if marker == 0xFF:  # fill byte
                k += 1
                continue
            if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7:
                k += 2
                continue
            (length,) = struct.unpack(">H", head[k + 2:k + 4])
            if marker in _SOF and k + 9 <= len(head):
                h, w = struct.unpack(">HH", head[k + 5:k + 9])
                return "JPEG", int(w), int(h)
            k += 2 + length
        return "JPEG", None, None
    return None


def check_photo(path) -> tuple[int, int]:
    """The (width, height) of the PNG or JPEG photo ``path``, from its header alone (nothing is decoded).

    Only a regular file is opened (a FIFO, a device or a folder is refused
    at once, without blocking); a file larger than :data:`MAX_PHOTO_BYTES`
    or a header claiming more than :data:`MAX_PIXELS` pixels is refused
    before any decoder sees it.

    Raises
    ------
    UsageError
        Naming the file.
    """
    path = Path(path).expanduser()
    head = read_bytes(path, what="photo", limit=MAX_PHOTO_BYTES, head=1 << 16)
    found = _header_size(head)
    if found is None:
        raise UsageError(f"{path}: not a PNG or JPEG image")
    fmt, w, h = found
    if w is not None and h is not None:
        if w < 1 or h < 1:
            raise UsageError(f"{path}: its {fmt} header says {w} x {h} pixels")
        if w * h > MAX_PIXELS:
            raise UsageError(f"{path}: {w} x {h} pixels is more than {MAX_PIXELS:,}")
    return (w or 0), (h or 0)


def read_photo(path, *, scale: float | None = None, offset=None, fit_to=None) -> Photo:
    """Read a PNG or JPEG photo from this machine.

    Parameters
    ----------
    path : path
    scale : float, optional
        mm per pixel; default: the photo's width spans ``fit_to``'s width.
    offset : (float, float), optional
        mm of the top-left corner; default: centred on ``fit_to``'s centre.
    fit_to : ((xmin, ymin), (xmax, ymax)), optional
        A box (mm) for the default placement (default: 2000 x 1200 mm around (200, 400)).

    Raises
    ------
    UsageError
        Naming the file: missing, unreadable, not a PNG/JPEG or too large.
    """
    from PIL import Image, UnidentifiedImageError

    path = Path(path).expanduser()
    check_photo(path)  # a regular file whose header is a PNG or JPEG of at most MAX_PIXELS
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            im = Image.open(path)
        with im:
            if im.format not in ("PNG", "JPEG"):
                raise UsageError(f"{path}: a photo must be PNG or JPEG, not {im.format}")
            if im.width * im.height > MAX_PIXELS:
                raise UsageError(f"{path}: {im.width} x {im.height} pixels is more than {MAX_PIXELS:,}")
            pixels = np.asarray(im.convert("RGB"))
    except FileNotFoundError:
        raise UsageError(f"{path}: no such photo") from None
    except UnidentifiedImageError:
        raise UsageError(f"{path}: not a PNG or JPEG image") from None
    except (Image.DecompressionBombError, Image.DecompressionBombWarning):  # a header this module did not read
        raise UsageError(f"{path}: more pixels than a photo may have ({MAX_PIXELS:,})") from None
    except (OSError, ValueError) as exc:
        raise UsageError(f"{path}: cannot read the photo ({exc})") from None
    h, w = pixels.shape[:2]
    (x0, y0), (x1, y1) = fit_to if fit_to is not None else ((-800.0, -200.0), (1200.0, 1000.0))
    if scale is None:
        scale = max(x1 - x0, 1.0) * 1.15 / w
    scale = _positive(scale, f"{path}: photo scale")
    if offset is None:
        cx, cy = (x0 + x1) / 2.0, (y0 + y1) / 2.0
        offset = (cx - scale * w / 2.0, cy + scale * h / 2.0)
    offset = np.asarray(offset, dtype=float).reshape(2)
    if not np.all(np.isfinite(offset)):
        raise UsageError(f"{path}: photo offset must be finite")
    return Photo(path.resolve(), pixels, scale, offset)


def photo_from_table(bike) -> Photo | None:
    """The photo a bike file's ``[photo]`` table names (None without one).

    ``file`` is relative to the bike file's folder.  A table that is not
    ``file`` (text), ``scale`` (positive number) and ``offset`` (two numbers)
    is a :class:`~linkage.errors.BikeFileError` naming the file.
    """
    table = bike.sections.get(TABLE) if hasattr(bike.sections, "get") else None
    if table is None:
        return None
    where = f"{bike.source or 'bike'}: [photo]"
    if not hasattr(table, "get") or not isinstance(table.get("file"), str):
        raise BikeFileError(f"{where} needs file = \"PHOTO.jpg\"")
    keys = ("file", "scale", "offset", "mirror", "turns", "opacity", "angle")
    unknown = set(table) - set(keys)
    if unknown:
        raise BikeFileError(f"{where}: unknown key {sorted(unknown)[0]!r} ({', '.join(keys)})")
    mirror, turns, opacity = table.get("mirror", 0), table.get("turns", 0), table.get("opacity", 0.6)
    angle = table.get("angle", 0.0)
    if isinstance(angle, bool) or not isinstance(angle, (int, float)) or not math.isfinite(angle):
        raise BikeFileError(f"{where}: angle must be a finite number of degrees")
    if isinstance(mirror, bool) or mirror not in (0, 1):
        raise BikeFileError(f"{where}: mirror must be 0 or 1")
    if not isinstance(turns, int) or isinstance(turns, bool) or not 0 <= turns <= 3:
        raise BikeFileError(f"{where}: turns must be 0, 1, 2 or 3 (quarter turns counter-clockwise)")
    if isinstance(opacity, bool) or not isinstance(opacity, (int, float)) or not 0.1 <= opacity <= 1.0:
        raise BikeFileError(f"{where}: opacity must be a number from 0.1 to 1")
    scale, offset = table.get("scale"), table.get("offset")
    try:
        if scale is not None:
            scale = _positive(scale, "scale")
        if offset is not None:
            offset = np.asarray(offset, dtype=float).reshape(2)
            if not np.all(np.isfinite(offset)):
                raise ValueError
    except (UsageError, TypeError, ValueError):
        raise BikeFileError(f"{where}: scale must be a positive number and offset two finite numbers") from None
    folder = Path(bike.source).parent if bike.source is not None else Path.cwd()
    file = Path(table["file"])
    photo = read_photo(file if file.is_absolute() else folder / file, scale=scale, offset=offset)
    return replace(photo, mirror=bool(mirror), turns=turns, opacity=float(opacity), angle=float(angle))


def photo_table(photo: Photo, *, folder) -> dict:
    """The ``[photo]`` table for ``photo`` in a bike file saved in ``folder`` (file relative when inside it)."""
    folder = Path(folder).resolve()
    try:
        file = str(photo.file.relative_to(folder))
    except ValueError:
        file = str(photo.file)
    return {"file": file, "scale": float(photo.scale),
            "offset": [round(float(photo.offset[0]), 4), round(float(photo.offset[1]), 4)],
            "mirror": int(bool(photo.mirror)), "turns": int(photo.turns) % 4, "opacity": round(float(photo.opacity), 3),
            "angle": round(float(photo.angle), 6)}
