"""A camera walking a forest trail, rendered with known truth.

The ground is a plane: image and ground are related by a homography, so each frame's ground
is one ``cv2.warpPerspective`` of a world texture (2 cm texels: leaf litter, grass, the worn
trail band) times a second, wrapped one of fine detail (2 mm texels) that fades with distance.
Tree trunks are vertical cylinders drawn far to near; the sky and canopy are a panorama that
turns with the camera. Everything is vectorised; a frame costs a few OpenCV calls.

Truth per frame: the trail's centre line projected into the image (up to 10 points from the
bottom row to where the trail reaches the horizon row or leaves the view), the camera pose,
and which frames carry glare or motion blur.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from ..core.geometry import REF_HORIZON, REF_SIZE_WH

TEXEL = 0.02  # m per texel of the world texture
DETAIL_TEXEL = 0.002  # m per texel of the wrapped detail texture
TRAIL_HALF_WIDTH = 0.55  # m
CAMERA_HEIGHT = 1.5  # m
WALK_SPEED = 1.3  # m/s
PITCH_DEG = 10.0  # camera looks down this much
HFOV_DEG = 66.0
FAR = 45.0  # m: the farthest ground rendered (all haze there)
HAZE_FROM = 18.0  # m: the haze starts
TRUTH_FAR = 25.0  # m: where the truth line ends: beyond, the trail fades into the haze
FORK_AHEAD = 2.5  # m: the fork reaches the bottom of the view about halfway through a walk
FORK_SPREAD = 0.45  # the branch leaves the trail at atan(0.45), ~24 degrees


@dataclass(frozen=True)
class WalkSpec:
    """What to render."""

    seconds: float = 10.0
    fps: float = 30.0
    size_wh: tuple[int, int] = (1280, 720)
    seed: int = 0
    curves: bool = False
    glare: bool = False
    blur: bool = False
    obstacles: bool = False
    #: A second trail branches off ahead: seen in the distance first, its fork comes down
    #: to the bottom of the view halfway through the walk, then it leaves by a side.
    fork: bool = False

    @property
    def n_frames(self) -> int:
        return max(1, int(round(self.seconds * self.fps)))


@dataclass(frozen=True)
class Pose:
    """Camera pose at one frame: position (m) and yaw/pitch/roll (rad)."""

    x: float
    height: float
    z: float
    yaw: float
    pitch: float
    roll: float


def _rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


_CAM_TO_WORLD_AXES = np.diag([1.0, -1.0, 1.0])  # camera x right, y down, z forward


def camera_to_world(pose: Pose) -> np.ndarray:
    """Rotation taking camera-frame vectors (x right, y down, z ahead) to the world
    (X right, Y up, Z along the trail)."""
    return _rot_y(pose.yaw) @ _CAM_TO_WORLD_AXES @ _rot_x(-pose.pitch) @ _rot_z(pose.roll)


def _noise(rng: np.random.Generator, shape_hw, octaves) -> np.ndarray:
    """Sum of bicubic-upsampled random grids: (cell size px, amplitude) per octave."""
    h, w = shape_hw
    acc = np.zeros((h, w), np.float32)
    for cell, amp in octaves:
        gh, gw = h // cell + 3, w // cell + 3
        small = rng.random((gh, gw)).astype(np.float32)
        big = cv2.resize(small, (gw * cell, gh * cell), interpolation=cv2.INTER_CUBIC)
        acc += amp * big[cell : cell + h, cell : cell + w]
    return acc


def _periodic_noise(rng: np.random.Generator, shape_hw, octaves) -> np.ndarray:
    """Like :func:`_noise`, but tiling seamlessly in both directions (for wrapping); the
    sides must be multiples of every octave's cell size."""
    h, w = shape_hw
    acc = np.zeros((h, w), np.float32)
    for cell, amp in octaves:
        gh, gw = h // cell, w // cell
        grid = np.pad(rng.random((gh, gw)).astype(np.float32), 2, mode="wrap")
        big = cv2.resize(grid, ((gw + 4) * cell, (gh + 4) * cell), interpolation=cv2.INTER_CUBIC)
        acc += amp * big[2 * cell : 2 * cell + h, 2 * cell : 2 * cell + w]
    return acc


@dataclass
class TrailWalk:
    """A rendered walk: textures and trees are made once, frames on demand (``frame(k)``)."""

    spec: WalkSpec
    rng: np.random.Generator = field(init=False, repr=False)

    def __post_init__(self) -> None:
        spec = self.spec
        self.rng = np.random.default_rng(spec.seed)
        w, h = spec.size_wh
        self.f = (w / 2) / math.tan(math.radians(HFOV_DEG / 2))
        self.K = np.array([[self.f, 0, w / 2 - 0.5], [0, self.f, h / 2 - 0.5], [0, 0, 1.0]])
        self.label_horizon = REF_HORIZON * h / REF_SIZE_WH[1]
        self._curve_params()
        self.z_end = WALK_SPEED * spec.seconds + FAR + 5
        self.x_half = 20.0
        self._make_world()
        self._make_detail()
        self._make_canopy()
        self._make_trees()
        self._make_troubles()

    # ----------------------------------------------------------------- the trail

    def _curve_params(self) -> None:
        r = self.rng
        if self.spec.curves:
            self._waves = [
                (r.uniform(2.0, 3.2), r.uniform(26, 34), r.uniform(0, 2 * math.pi)),
                (r.uniform(0.8, 1.4), r.uniform(11, 15), r.uniform(0, 2 * math.pi)),
            ]
        else:
            self._waves = [(r.uniform(0.2, 0.4), r.uniform(40, 60), r.uniform(0, 2 * math.pi))]

    def trail_x(self, z: np.ndarray | float) -> np.ndarray:
        """Lateral position (m) of the trail's centre line at distance ``z`` along the walk."""
        z = np.asarray(z, float)
        x = np.zeros_like(z)
        for amp, length, phase in self._waves:
            x = x + amp * (np.sin(2 * np.pi * z / length + phase) - math.sin(phase))
        return x

    @property
    def fork_z(self) -> float:
        """Where (m along the walk) the branch leaves the trail: the camera is over it
        halfway through the walk."""
        return WALK_SPEED * self.spec.seconds / 2 + FORK_AHEAD

    @property
    def fork_side(self) -> float:
        return 1.0 if self.spec.seed % 2 == 0 else -1.0

    def branch_x(self, z: np.ndarray | float) -> np.ndarray:
        """Lateral position (m) of the branch's centre line at ``z`` (from the fork on: it
        leaves the trail at FORK_ANGLE, bending away a little more as it goes)."""
        z = np.asarray(z, float)
        d = np.maximum(z - self.fork_z, 0.0)
        return self.trail_x(z) + self.fork_side * (FORK_SPREAD * d + 0.01 * d**2)

    def trail_slope(self, z: float) -> float:
        return float(
            sum(
                amp * 2 * math.pi / length * math.cos(2 * math.pi * z / length + phase)
                for amp, length, phase in self._waves
            )
        )

    # ----------------------------------------------------------------- world

    def _world_to_texel(self) -> np.ndarray:
        """Texel (u, v) -> world (X, Z, 1)."""
        return np.array([[TEXEL, 0, -self.x_half], [0, TEXEL, -4.0], [0, 0, 1.0]])

    def _make_world(self) -> None:
        r = self.rng
        tw = int(2 * self.x_half / TEXEL)
        th = int((self.z_end + 4.0) / TEXEL)
        litter = _noise(r, (th, tw), [(64, 0.35), (16, 0.35), (4, 0.2), (1, 0.1)])
        grass = _noise(r, (th, tw), [(128, 0.6), (32, 0.4)])
        base = np.empty((th, tw, 3), np.float32)
        # Leaf litter: browns and oranges (BGR).
        base[..., 0] = 30 + 50 * litter
        base[..., 1] = 55 + 80 * litter
        base[..., 2] = 80 + 110 * litter
        green = np.clip((grass - 0.55) * 5, 0, 1)[..., None]
        grass_col = np.stack([40 + 40 * litter, 90 + 90 * litter, 50 + 40 * litter], -1)
        base = base * (1 - green) + grass_col * green
        # The trail band, with a ragged edge and its own packed-earth texture.
        zs = -4.0 + (np.arange(th) + 0.5) * TEXEL
        xs = -self.x_half + (np.arange(tw) + 0.5) * TEXEL
        centre = self.trail_x(zs)[:, None]
        ragged = 0.12 * (_noise(r, (th, tw), [(24, 1.0)]) - 0.5)
        dist = np.abs(xs[None, :] - centre)
        if self.spec.fork:
            branch = np.abs(xs[None, :] - self.branch_x(zs)[:, None])
            dist = np.where((zs >= self.fork_z)[:, None], np.minimum(dist, branch), dist)
        dist = dist + ragged
        band = np.clip((TRAIL_HALF_WIDTH - dist) / 0.12, 0, 1)[..., None]
        earth = _noise(r, (th, tw), [(8, 0.5), (2, 0.3), (1, 0.2)])
        trail_col = np.stack([70 + 60 * earth, 100 + 70 * earth, 125 + 80 * earth], -1)
        base = base * (1 - band) + trail_col * band
        self.trail_mask = (band[..., 0] > 0.5).astype(np.uint8) * 255
        if self.spec.obstacles:
            self._fallen_logs(base, zs, xs, centre)
        self.world = np.clip(base, 0, 255).astype(np.uint8)

    def _fallen_logs(self, base, zs, xs, centre) -> None:
        r = self.rng
        walk_len = WALK_SPEED * self.spec.seconds
        for z0 in r.uniform(6, max(7.0, walk_len + 10), size=3):
            half = r.uniform(0.12, 0.2)
            rows = np.nonzero(np.abs(zs - z0) < half)[0]
            if len(rows) == 0:
                continue
            c = float(centre[rows[0], 0])
            cols = np.nonzero(np.abs(xs - c) < r.uniform(1.0, 2.0))[0]
            shade = 0.6 + 0.4 * np.cos((zs[rows] - z0) / half * np.pi / 2)[:, None, None]
            base[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1] = (
                np.array([35, 50, 70], np.float32) * shade
            )

    def _make_detail(self) -> None:
        n = 1024
        d = _periodic_noise(self.rng, (n, n), [(64, 0.3), (16, 0.35), (4, 0.25), (1, 0.1)])
        d = (d - d.mean()) / (d.std() + 1e-6)
        self.detail = np.clip(128 + 38 * d, 0, 255).astype(np.uint8)

    def _make_canopy(self) -> None:
        w, h = self.spec.size_wh
        # A 360-degree panorama (wraps seamlessly as the camera turns); 400 spare rows for
        # the pitch to move over.
        pw = int(math.ceil(2 * math.pi * self.f / 96) * 96)
        ph = int(math.ceil((h + 400) / 96) * 96)
        leaves = _periodic_noise(self.rng, (ph, pw), [(96, 0.5), (24, 0.3), (6, 0.2)])
        sky = np.clip((leaves - 0.62) * 6, 0, 1)
        canopy = np.stack([35 + 40 * leaves, 70 + 70 * leaves, 45 + 35 * leaves], -1)
        sky_col = np.array([235, 225, 215], np.float32)
        pano = canopy * (1 - sky[..., None]) + sky_col * sky[..., None]
        # Darker towards the ground line, where the forest's undergrowth is.
        rows = np.linspace(0, 1, ph)[:, None, None]
        pano = pano * (1.0 - 0.45 * rows)
        self.canopy = np.clip(pano, 0, 255).astype(np.uint8)

    def _make_trees(self) -> None:
        r = self.rng
        n = int(0.025 * (2 * self.x_half) * self.z_end)
        zs = r.uniform(0, self.z_end, n)
        xs = r.uniform(-self.x_half, self.x_half, n)
        keep = np.abs(xs - self.trail_x(zs)) > 1.3
        if self.spec.fork:  # no trunk on the branch either
            keep &= (zs < self.fork_z - 1.0) | (np.abs(xs - self.branch_x(zs)) > 1.3)
        trees = [(x, z) for x, z in zip(xs[keep], zs[keep], strict=True)]
        if self.spec.obstacles:
            # Trunks right at the trail's edge: as the camera passes, they cross the path.
            for z in r.uniform(4, WALK_SPEED * self.spec.seconds + 8, size=4):
                side = r.choice([-1.0, 1.0])
                trees.append((float(self.trail_x(z)) + side * r.uniform(0.75, 0.95), z))
        self.trees = [
            (x, z, r.uniform(0.1, 0.32), r.uniform(0.55, 1.0), r.uniform(-0.15, 0.15))
            for x, z in trees
        ]

    def _make_troubles(self) -> None:
        r = self.rng
        n = self.spec.n_frames
        self.glare_strength = np.zeros(n)
        self.blur_length = np.zeros(n)
        if self.spec.glare:
            length = max(3, int(0.6 * self.spec.fps))
            start = int(r.integers(n // 4, max(n // 4 + 1, n - length)))
            t = np.linspace(0, math.pi, length)
            self.glare_strength[start : start + length] = np.sin(t) ** 2
            self.glare_xy = (
                r.uniform(0.25, 0.75) * self.spec.size_wh[0],
                r.uniform(0.05, 0.2) * self.spec.size_wh[1],
            )
        if self.spec.blur:
            for _ in range(2):
                length = max(3, int(0.5 * self.spec.fps))
                start = int(r.integers(0, max(1, n - length)))
                t = np.linspace(0, math.pi, length)
                self.blur_length[start : start + length] = np.maximum(
                    self.blur_length[start : start + length], 1 + 16 * np.sin(t)
                )
        self.blur_angle = r.uniform(-0.5, 0.5)

    # ----------------------------------------------------------------- camera

    def pose(self, k: int) -> Pose:
        t = k / self.spec.fps
        z = WALK_SPEED * t
        step = 2 * math.pi * 1.9 * t  # about two steps a second
        sway = 0.05 * math.sin(step / 2)
        x = float(self.trail_x(z)) + sway
        look = z + 4.0
        yaw = math.atan2(float(self.trail_x(look)) - x, look - z) + 0.015 * math.sin(step / 2)
        return Pose(
            x=x,
            height=CAMERA_HEIGHT + 0.02 * math.sin(step),
            z=z,
            yaw=yaw,
            pitch=math.radians(PITCH_DEG) + 0.008 * math.sin(step + 0.7),
            roll=0.01 * math.sin(step / 2 + 0.3),
        )

    def world_to_image(self, pose: Pose) -> np.ndarray:
        """The homography taking ground points (X, Z, 1) to image pixels."""
        r_wc = camera_to_world(pose).T
        c = np.array([pose.x, pose.height, pose.z])
        return self.K @ np.column_stack([r_wc[:, 0], r_wc[:, 2], -r_wc @ c])

    def project(self, pose: Pose, pts_xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Image positions (N, 2) and camera depths (N,) of world points (N, 3)."""
        r_wc = camera_to_world(pose).T
        cam = (np.asarray(pts_xyz, float) - [pose.x, pose.height, pose.z]) @ r_wc.T
        depth = cam[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            img = (cam @ self.K.T)[:, :2] / depth[:, None]
        return img, depth

    def _ground_depth(self, pose: Pose) -> np.ndarray:
        """Camera depth (z) of the ground seen at each pixel; -1 where the ray misses it."""
        w, h = self.spec.size_wh
        row = camera_to_world(pose)[1] @ np.linalg.inv(self.K)  # world-Y of ray (u, v, 1)
        u = (row[0] * np.arange(w, dtype=np.float32))[None, :]
        v = (row[1] * np.arange(h, dtype=np.float32) + row[2])[:, None]
        down = -(u + v).astype(np.float32)  # > 0 where the ray goes down to the ground
        depth = cv2.divide(float(pose.height), cv2.max(down, 1e-6))
        depth[down <= 1e-6] = -1.0
        return depth

    # ----------------------------------------------------------------- rendering

    def frame(self, k: int) -> np.ndarray:
        """Frame ``k`` as a BGR uint8 image."""
        return self.render(k, with_mask=False)[0]

    def render(self, k: int, with_mask: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """Frame ``k`` and (``with_mask``) its trail mask: 255 where the ground seen is the
        trail band, trunks not considered."""
        w, h = self.spec.size_wh
        pose = self.pose(k)
        h_world = self.world_to_image(pose)
        h_tex = h_world @ self._world_to_texel()
        ground = cv2.warpPerspective(
            self.world,
            h_tex,
            (w, h),
            flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=(60, 95, 130),
        )
        depth = self._ground_depth(pose)
        # Fine detail where the ground is near (it fades from 5 to 14 m): warp only the rows
        # that need it. OpenCV ops throughout: SIMD and threaded.
        near_rows = np.nonzero(((depth > 0) & (depth < 14.0)).any(axis=1))[0]
        g = ground.astype(np.float32)
        if len(near_rows):
            r0 = int(near_rows[0])
            shift = np.array([[1, 0, 0], [0, 1, -r0], [0, 0, 1.0]])
            scale = np.array([[DETAIL_TEXEL, 0, 0], [0, DETAIL_TEXEL, 0], [0, 0, 1.0]])
            detail = cv2.warpPerspective(
                self.detail,
                shift @ h_world @ scale,
                (w, h - r0),
                flags=cv2.INTER_LINEAR,
                borderMode=cv2.BORDER_WRAP,
            )
            near = cv2.min(cv2.max((14.0 - depth[r0:]) / 9.0, 0.0), 1.0)
            mod = cv2.add(
                cv2.multiply(cv2.subtract(detail, 128, dtype=cv2.CV_32F), near, scale=1 / 128), 1.0
            )
            g[r0:] = cv2.multiply(g[r0:], cv2.merge([mod, mod, mod]))
        far_rows = np.nonzero((depth > HAZE_FROM).any(axis=1))[0]
        if len(far_rows):
            r1 = int(far_rows[-1]) + 1
            haze = cv2.min(cv2.max((depth[:r1] - HAZE_FROM) / (FAR - HAZE_FROM), 0.0), 1.0)
            haze3 = cv2.merge([haze, haze, haze])
            g[:r1] = cv2.add(
                cv2.multiply(g[:r1], cv2.subtract(1.0, haze3)),
                cv2.multiply(haze3, (150.0, 160.0, 150.0, 0.0)),
            )
        sel = ((depth > 0) & (depth < FAR)).astype(np.uint8)
        out = self._sky(pose)
        cv2.copyTo(cv2.convertScaleAbs(g), sel, out)
        mask = None
        if with_mask:
            mask = cv2.warpPerspective(self.trail_mask, h_tex, (w, h), flags=cv2.INTER_NEAREST)
            mask = cv2.bitwise_and(mask, mask, mask=sel)
        self._draw_trees(out, pose)
        self._troubles(out, k)
        return out, mask

    def _sky(self, pose: Pose) -> np.ndarray:
        w, h = self.spec.size_wh
        pw = self.canopy.shape[1]
        col0 = (int(round(pose.yaw * pw / (2 * math.pi))) - w // 2) % pw
        row0 = int(np.clip(200 - (pose.pitch - math.radians(PITCH_DEG)) * self.f, 0, 400))
        band = self.canopy[row0 : row0 + h]
        if col0 + w <= pw:
            return band[:, col0 : col0 + w].copy()
        return np.concatenate([band[:, col0:], band[:, : col0 + w - pw]], axis=1)

    def _draw_trees(self, out: np.ndarray, pose: Pose) -> None:
        w, h = self.spec.size_wh
        items = []
        for x, z, radius, shade, hue in self.trees:
            if not 0.8 < z - pose.z < FAR:
                continue
            base_top = np.array([[x, 0.0, z], [x, 9.0, z]])
            img, depth = self.project(pose, base_top)
            if (depth <= 0.3).any():
                continue
            half = self.f * radius / depth[0]
            if img[:, 0].max() + half < 0 or img[:, 0].min() - half >= w:
                continue
            items.append((depth[0], img, half, shade, hue))
        for depth, img, half, shade, hue in sorted(items, key=lambda t: -t[0]):
            (bx, by), (tx, ty) = img
            quad = np.array(
                [[bx - half, by], [bx + half, by], [tx + half * 0.9, ty], [tx - half * 0.9, ty]]
            )
            fog = min(1.0, max(0.0, (depth - 15.0) / 40.0))
            colour = np.array([45 + 30 * hue, 60 + 25 * hue, 75], float) * shade
            colour = colour * (1 - fog) + np.array([120, 130, 125]) * fog
            cv2.fillConvexPoly(
                out,
                np.round(quad * 16).astype(np.int32),
                tuple(float(c) for c in colour),
                cv2.LINE_AA,
                4,
            )
            if half > 3:  # bark: a few darker vertical furrows
                for off in (-0.45, -0.1, 0.3):
                    p0 = (int((bx + off * half) * 16), int(by * 16))
                    p1 = (int((tx + off * half * 0.9) * 16), int(ty * 16))
                    cv2.line(
                        out,
                        p0,
                        p1,
                        tuple(float(c) * 0.6 for c in colour),
                        max(1, int(half * 0.12)),
                        cv2.LINE_AA,
                        4,
                    )

    def _troubles(self, out: np.ndarray, k: int) -> None:
        w, h = self.spec.size_wh
        if self.blur_length[k] >= 2:
            n = int(round(self.blur_length[k]))
            kernel = np.zeros((n, n), np.float32)
            c = (n - 1) / 2
            dx, dy = math.cos(self.blur_angle), math.sin(self.blur_angle)
            cv2.line(
                kernel,
                (int(round(c - dx * c)), int(round(c - dy * c))),
                (int(round(c + dx * c)), int(round(c + dy * c))),
                1.0,
                1,
            )
            kernel /= kernel.sum()
            cv2.filter2D(out, -1, kernel, dst=out)
        s = self.glare_strength[k]
        if s > 0.01:
            gx, gy = self.glare_xy
            yy, xx = np.ogrid[0:h, 0:w]
            d2 = ((xx - gx) ** 2 + (yy - gy) ** 2) / (0.35 * w) ** 2
            glow = 255 * s * (np.exp(-d2 * 3) + 0.35 * np.exp(-d2 * 0.5))
            streak = (
                255
                * s
                * 0.5
                * np.exp(-((yy - gy) ** 2) / (0.01 * h) ** 2)
                * np.exp(-np.abs(xx - gx) / (0.5 * w))
            )
            add = (glow + streak).astype(np.float32)
            out[:] = np.clip(out.astype(np.float32) + add[..., None], 0, 255).astype(np.uint8)

    # ----------------------------------------------------------------- truth

    def truth_line(self, k: int, n_points: int = 10) -> np.ndarray | None:
        """The trail centre in frame ``k``: up to ``n_points`` (x, y) from the bottom row to
        where the trail reaches the horizon row, leaves the view, or fades into the haze
        (TRUTH_FAR); None if not in view."""
        pose = self.pose(k)
        zs = pose.z + np.arange(0.3, TRUTH_FAR, 0.05)
        return self._line_in_view(pose, self.trail_x(zs), zs, n_points, distant=False)

    def branch_line(self, k: int, n_points: int = 10) -> np.ndarray | None:
        """The branch's centre in frame ``k`` (a fork walk): from the fork, or from the
        bottom row once the fork is behind it, up as :meth:`truth_line`; None if not in view.
        Before the fork comes down to the bottom this is a distant path: its first point is
        the fork, on the trail's line."""
        if not self.spec.fork:
            return None
        pose = self.pose(k)
        zs = np.arange(max(pose.z + 0.3, self.fork_z), pose.z + TRUTH_FAR, 0.05)
        if len(zs) < 2:
            return None
        return self._line_in_view(pose, self.branch_x(zs), zs, n_points, distant=True)

    def _line_in_view(self, pose, xs, zs, n_points: int, distant: bool) -> np.ndarray | None:
        w, h = self.spec.size_wh
        pts = np.column_stack([xs, np.zeros_like(zs), zs])
        img, depth = self.project(pose, pts)
        ok = depth > 0.1
        img = img[ok]
        if len(img) < 2:
            return None
        # From the bottom row up: start where the line enters the image at the bottom (or,
        # a distant line, at its own first point when that is in view already).
        below = img[:, 1] > h - 1
        if below.all():
            return None
        i0 = int(np.argmax(~below))
        if distant and i0 == 0 and not 0 <= img[0, 0] <= w - 1:
            return None
        line = [img[i0]]
        if i0 > 0:  # interpolate the crossing of the bottom row
            a, b = img[i0 - 1], img[i0]
            t = (a[1] - (h - 1)) / (a[1] - b[1])
            line = [a + t * (b - a)]
        for p in img[i0:]:
            if p[1] <= self.label_horizon or not 0 <= p[0] <= w - 1:
                break
            if p[1] < line[-1][1] - 0.5:
                line.append(p)
        line = np.array(line)
        if len(line) < 2 or not 0 <= line[0, 0] <= w - 1:
            return None
        seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
        arc = np.concatenate([[0], np.cumsum(seg)])
        if arc[-1] < 10:
            return None
        at = np.linspace(0, arc[-1], min(n_points, len(line)))
        return np.column_stack([np.interp(at, arc, line[:, 0]), np.interp(at, arc, line[:, 1])])

    def dense_truth(self, n_points: int = 400) -> dict[int, np.ndarray]:
        """The true centre line of every frame where it is in view, densely sampled (a label
        file's ten points cut the corners of a winding trail)."""
        out = {}
        for k in range(self.spec.n_frames):
            line = self.truth_line(k, n_points=n_points)
            if line is not None:
                out[k] = line
        return out

    def dense_paths(self, n_points: int = 400) -> dict[int, list[np.ndarray]]:
        """:meth:`dense_truth` with the branch of a fork walk: frame -> [trail, branch]
        (the branch where it is in view)."""
        out = {}
        for k, line in self.dense_truth(n_points).items():
            branch = self.branch_line(k, n_points=n_points)
            out[k] = [line] if branch is None else [line, branch]
        return out
