# Copyright 2026 fuzzy_yaw_ros maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Fast decoders of the fixed-layout messages the trainer reads (little-endian CDR).

Each gives what extractors.py gives from a deserialized message; decoder_for picks the fast one
only when the bag defines the type as the default typestore does and the data is little-endian.
Offsets are absolute in the buffer; CDR alignment counts from the end of the 4-byte header.
"""

from collections.abc import Callable
import operator
import struct
from typing import Any

from rosbags.typesys.store import Typestore

from .extractors import GENERIC_EXTRACTORS
from .records import CameraInfoFields, Hypothesis, StampedPose
from ..typestore import default_typestore
from ...errors import DecodeError
from ...msgtypes import CAMERA_INFO, DETECTION_ARRAY, POSE_STAMPED, ROI, TRANSFORM_STAMPED

_U32 = struct.Struct('<I')
_HDR = struct.Struct('<iII')
_I32U32 = struct.Struct('<iI')
_POSE7 = struct.Struct('<7d')  # x, y, z, qx, qy, qz, qw
_D = struct.Struct('<d')
_BBOX = struct.Struct('<5d')  # center.position.x, .y, center.theta, size_x, size_y
_ROI = struct.Struct('<4I')
_HEIGHT_WIDTH = struct.Struct('<2I')
_K9 = struct.Struct('<9d')
# CameraInfoFields(...) without the NamedTuple's Python-level __new__ (one per message).
_new_camera_info = tuple.__new__


def _align(off, n):
    rel = off - 4
    return off + (-rel) % n


def _header(raw):
    """(stamp_ns, offset after frame_id) of a message that starts with std_msgs/Header."""
    sec, nsec = _I32U32.unpack_from(raw, 4)
    (n,) = _U32.unpack_from(raw, 12)
    end = 16 + n
    if end > len(raw):
        raise DecodeError('frame_id runs past the end of the message')
    return sec * 1_000_000_000 + nsec, end


def _header_at(raw, off):
    off = _align(off, 4)
    sec, nsec = _I32U32.unpack_from(raw, off)
    (n,) = _U32.unpack_from(raw, off + 8)
    end = off + 12 + n
    if end > len(raw):
        raise DecodeError('frame_id runs past the end of the message')
    return sec * 1_000_000_000 + nsec, end


def _string(raw, off):
    off = _align(off, 4)
    (n,) = _U32.unpack_from(raw, off)
    end = off + 4 + n
    if n == 0 or end > len(raw):
        raise DecodeError('string length runs past the end of the message')
    return raw[off + 4:end - 1].decode('utf-8', 'replace'), end


def decode_pose_stamped(raw: bytes) -> StampedPose:
    """
    (stamp_ns, x, y, z, qx, qy, qz, qw) of a geometry_msgs/PoseStamped.

    Layout: 4-byte encapsulation, stamp sec int32 + nanosec uint32, frame_id
    (uint32 length incl. NUL, bytes), pad to 8 (relative to byte 4), 7 doubles.
    """
    sec, nsec, n = _HDR.unpack_from(raw, 4)
    off = 16 + n
    if n > len(raw):
        raise DecodeError('frame_id runs past the end of the message')
    return (sec * 1_000_000_000 + nsec,) + _POSE7.unpack_from(raw, off + ((4 - off) & 7))


def decode_transform_stamped(raw: bytes) -> StampedPose:
    """(stamp_ns, x, y, z, qx, qy, qz, qw) of a geometry_msgs/TransformStamped."""
    stamp, off = _header(raw)
    off = _align(off, 4)
    (n,) = _U32.unpack_from(raw, off)
    return (stamp,) + _POSE7.unpack_from(raw, _align(off + 4 + n, 8))


def pose_layout(msgtype: str, raw: bytes
                ) -> tuple[Callable[[bytes], tuple[Any, ...]], int, tuple[int, ...]] | None:
    """
    (unpack_from, k, lengths) reading pose messages laid out like `raw`, or None.

    For the trainer's hot loop: ``v = unpack_from(msg)`` gives (endianness,
    sec, nsec, *string lengths, x, y, z, qx, qy, qz, qw); the message has this
    layout, and the fields mean what decode_pose_stamped /
    decode_transform_stamped would read, exactly when ``v[0] == 1 and
    v[3:k] == lengths`` (otherwise use the decoder). None when raw is not
    little-endian CDR of msgtype.
    """
    try:
        if raw[1] != 1:
            return None
        (n,) = _U32.unpack_from(raw, 12)
        off = 16 + n
        lengths: tuple[int, ...]
        if msgtype == POSE_STAMPED:
            fmt, lengths = f'<xB2xiII{_align(off, 8) - 16}x7d', (n,)
            if n > len(raw):
                return None
        elif msgtype == TRANSFORM_STAMPED:
            if off > len(raw):
                return None
            at = _align(off, 4)
            (n2,) = _U32.unpack_from(raw, at)
            pad = _align(at + 4 + n2, 8) - (at + 4)
            fmt, lengths = f'<xB2xiII{n + at - off}xI{pad}x7d', (n, n2)
        else:
            return None
        unpack = struct.Struct(fmt).unpack_from
        unpack(raw)
    except (struct.error, IndexError):
        return None
    return unpack, 3 + len(lengths), lengths


def decode_camera_info(raw: bytes) -> CameraInfoFields:
    """
    CameraInfoFields(stamp_ns, width, height, distortion_model, d, k, frame_id) of a CameraInfo.

    Layout after the header: height, width (uint32 each, height first), then
    distortion_model (string), d (uint32 count, float64s aligned to 8), k (9
    float64), r, p, binning, roi.
    """
    stamp, off = _header(raw)
    frame_id = raw[16:off - 1].decode('utf-8', 'replace') if off > 16 else ''
    off = _align(off, 4)
    height, width = _HEIGHT_WIDTH.unpack_from(raw, off)
    model, off = _string(raw, off + 8) if _U32.unpack_from(raw, off + 8)[0] else ('', off + 12)
    off = _align(off, 4)
    (n,) = _U32.unpack_from(raw, off)
    off = _align(off + 4, 8)
    if n > 64 or off + 8 * (n + 9) > len(raw):
        raise DecodeError(f'CameraInfo d has {n} coefficients or runs past the end')
    d = struct.unpack_from(f'<{n}d', raw, off)
    k = _K9.unpack_from(raw, _align(off + 8 * n, 8))
    return _new_camera_info(CameraInfoFields, (stamp, width, height, model, d, k, frame_id))


def decode_region_of_interest(raw: bytes) -> tuple[int, int, int, int]:
    """(x_offset, y_offset, width, height) of a sensor_msgs/RegionOfInterest."""
    x, y, h, w = _ROI.unpack_from(raw, 4)
    return x, y, w, h


class _LayoutBuilder:
    """A struct format over a message, built while walking it field by field."""

    def __init__(self):
        self.fmt = ['<']
        self.pos = 0
        self.n = 0  # fields so far
        self.checks = []  # (field index, value the field must have)

    def field(self, off, code, size, expect=None):
        if off > self.pos:
            self.fmt.append(f'{off - self.pos}x')
        self.fmt.append(code)
        self.pos = off + size
        if expect is not None:
            self.checks.append((self.n, expect))
        self.n += 1
        return self.n - 1

    def build(self, end, dets):
        """(unpack_from, check, expected, dets): the struct spans the message up to end."""
        if end > self.pos:
            self.fmt.append(f'{end - self.pos}x')
        check = operator.itemgetter(*(i for i, _ in self.checks))  # >= 3 checks: a tuple
        expected = tuple(v for _, v in self.checks)
        return struct.Struct(''.join(self.fmt)).unpack_from, check, expected, dets


class Detection2DArrayDecoder:
    """
    Decodes vision_msgs 4.x Detection2DArray messages, remembering their layouts.

    Consecutive messages of a stream usually share one layout (same number of
    detections and hypotheses, same string lengths), so the layout found by
    walking a message is kept (by message length) as one struct that reads the
    next message in a single call; it is used only when every length field it
    covers matches, i.e. when the walk would have found the same offsets. Each
    decoder has its own cache: one per stream.
    """

    MAX_LAYOUTS = 64  # message lengths remembered; beyond, the cache starts afresh

    def __init__(self):
        self._layouts = {}  # message length -> layout of the last message of that length

    def decode(self, raw: bytes) -> tuple[int, list[Hypothesis]]:
        """
        Decode one message into (stamp_ns, candidates).

        candidates: [(class_id, score, (x1, y1, x2, y2)), ...], one per
        hypothesis (a detection without hypotheses gives one candidate with
        class '' and score 0), boxes are bbox.center.position ± size/2.
        """
        layout = self._layouts.get(len(raw))
        if layout is not None:
            unpack, check, expected, dets = layout
            try:
                v = unpack(raw)
            except struct.error:
                v = None
            if v is not None and check(v) == expected:
                cands = []
                for b, hyps in dets:
                    cx, cy, sx, sy = v[b], v[b + 1], v[b + 3], v[b + 4]
                    box = (cx - sx / 2.0, cy - sy / 2.0, cx + sx / 2.0, cy + sy / 2.0)
                    if hyps:
                        for c, k in hyps:
                            cands.append((v[c].decode('utf-8', 'replace'), v[k], box))
                    else:
                        cands.append(('', 0.0, box))
                return v[1] * 1_000_000_000 + v[2], cands
        stamp, cands, layout = _walk_detection2d_array(raw)
        if len(self._layouts) >= self.MAX_LAYOUTS:
            self._layouts.clear()
        self._layouts[len(raw)] = layout
        return stamp, cands


def _walk_detection2d_array(raw):
    """Decode a Detection2DArray field by field; also return the layout of this message."""
    lay = _LayoutBuilder()
    lay.field(1, 'B', 1, expect=raw[1])  # CDR endianness
    lay.field(4, 'i', 4)
    lay.field(8, 'I', 4)
    stamp, off = _header(raw)
    lay.field(12, 'I', 4, expect=off - 16)

    def string(off):
        off = _align(off, 4)
        text, end = _string(raw, off)
        lay.field(off, 'I', 4, expect=end - off - 4)
        return text, end, off

    def sequence_length(off, what):
        (n,) = _U32.unpack_from(raw, off)
        lay.field(off, 'I', 4, expect=n)
        if n > len(raw):
            raise DecodeError(f'{what} sequence length {n} exceeds the message')
        return n, off + 4

    ndet, off = sequence_length(_align(off, 4), 'detections')
    cands, dets = [], []
    for _ in range(ndet):
        _, end = _header_at(raw, off)
        at = _align(off, 4)
        lay.field(at + 8, 'I', 4, expect=end - at - 12)
        nres, off = sequence_length(_align(end, 4), 'results')
        hyps, fields = [], []
        for _ in range(nres):
            cls, end, at = string(off)
            c = lay.field(at + 4, f'{end - at - 5}s', end - at - 5)
            off = _align(end, 8)
            (score,) = _D.unpack_from(raw, off)
            k = lay.field(off, 'd', 8)
            hyps.append((cls, score))
            fields.append((c, k))
            off += 8 + 7 * 8 + 36 * 8  # score, pose.pose, pose.covariance
        off = _align(off, 8)
        cx, cy, _, sx, sy = _BBOX.unpack_from(raw, off)
        b = lay.field(off, '5d', 40)
        lay.n += 4  # '5d' is five fields
        off += 40
        _, off, _ = string(off)  # id
        box = (cx - sx / 2.0, cy - sy / 2.0, cx + sx / 2.0, cy + sy / 2.0)
        if hyps:
            cands.extend((cls, score, box) for cls, score in hyps)
        else:
            cands.append(('', 0.0, box))
        dets.append((b, tuple(fields)))
    return stamp, cands, lay.build(off, tuple(dets))


def fast_decoder(msgtype: str) -> Callable[[bytes], Any]:
    """Return a new fast decoder, decode(raw), of a supported type (little-endian CDR)."""
    if msgtype == DETECTION_ARRAY:
        return Detection2DArrayDecoder().decode
    return {POSE_STAMPED: decode_pose_stamped, TRANSFORM_STAMPED: decode_transform_stamped,
            CAMERA_INFO: decode_camera_info, ROI: decode_region_of_interest}[msgtype]


FAST_TYPES = (POSE_STAMPED, TRANSFORM_STAMPED, CAMERA_INFO, ROI, DETECTION_ARRAY)


def same_layout(store: Typestore, msgtype: str) -> bool:
    """Tell whether `store` defines msgtype exactly as the default store does."""
    default = default_typestore()
    if store is default:
        return True
    try:
        return store.hash_rihs01(msgtype) == default.hash_rihs01(msgtype)
    except Exception:
        return False


def decoder_for(store: Typestore, msgtype: str) -> Callable[[bytes], Any]:
    """
    Return decode(raw) for one of the supported types: fast when layouts agree.

    The fast decoders read little-endian CDR; anything else (big-endian data,
    a bag defining the type differently, a type without a fast decoder such as
    TFMessage) goes through the generic path.
    """
    extract = GENERIC_EXTRACTORS[msgtype]

    def generic(raw: bytes) -> Any:
        return extract(store.deserialize_cdr(raw, msgtype))

    if msgtype not in FAST_TYPES or not same_layout(store, msgtype):
        return generic
    fast = fast_decoder(msgtype)

    def decode(raw: bytes) -> Any:
        try:
            little_endian = raw[1] == 1
        except IndexError:
            raise DecodeError(f'{len(raw)}-byte message, shorter than a CDR header') from None
        if not little_endian:  # big-endian CDR: rare, take the generic path
            return generic(raw)
        return fast(raw)

    return decode
