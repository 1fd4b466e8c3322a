#!/usr/bin/env python3
"""Hatching density on a ground plane from the camera to the horizon (issue 15, docs/look.md).

    /usr/bin/python3 scripts/measure-hatch-density.py [--inkpass build/release/src/app/inkpass]
        [--workdir /tmp/hatch-density] [--size 640x480] [--bands 8] [--repeat 0.5] [--ink-below 192]

Writes a 400 x 400 scene-unit ground quad (UV = its x and z in scene units, so `repeat` counts
TAM tiles per unit in uv and object space alike), renders it with `inkpass render` from 1 unit
above it looking at the horizon, and hatches it at one mid tone (a Constant light of 0.35) in
screen, uv and object space (`Hatch` on the render's uv, uvd and pref). For each space it cuts
the plane's rows into BANDS bands of equal height from the bottom of the image (near) up to the
horizon and prints, per band:
- spacing: pixels of the band's rows and columns per two crossings between ink and paper (a
  stroke and the gap after it: the mean distance between stroke centres along the image
  axes); ink is a code below --ink-below, 192, since strokes are anti-aliased and a thin
  one's middle is grey;
- speckle: the share of the band's ink in 8-connected blobs of at most 4 pixels (aliasing:
  strokes broken into salt and pepper);
- ink: the share of the band's pixels that are ink (the tone, which should not drift).
The targets of issue 15: every band's spacing within a factor of 1.5 of the nearest band's,
and no band's speckle above the nearest band's (by more than 0.5% of its ink). It is a
measurement: it asserts nothing and exits 0 when it ran.
"""
import argparse
import os
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'tests', 'view'))
from browser_test import read_png  # noqa: E402  (a pure-Python PNG reader)

GROUND_OBJ = """# a ground quad, UV = (x, z) in scene units
v -200 0 -398
v 200 0 -398
v 200 0 2
v -200 0 2
vt -200 -398
vt 200 -398
vt 200 2
vt -200 2
vn 0 1 0
f 1/1/1 4/4/1 3/3/1 2/2/1
"""

GRAPH = """{ "format": "inkpass-graph", "version": 1, "frames": "1", "nodes": {
    "aovs":  { "type": "Read", "params": { "path": "ground.####.exr" } },
    "light": { "type": "Constant", "params": { "color": [0.35, 0.35, 0.35, 1], "channels": "rgb" } },
    "hatch": { "type": "Hatch", "inputs": { "light": "light", "uv": "aovs.uv", "uvd": "aovs.uvd",
                                              "alpha": "aovs.beauty", "pref": "aovs.pref" },
               "params": { "space": "%(space)s", "repeat": %(repeat)s, "rotation_deg": 30,
                           "tone_table": "measured", "no_uv": "paper" } },
    "out":   { "type": "Write", "inputs": { "image": "hatch" }, "params": { "path": "%(space)s.####.png" } } } }
"""


def run(cmd, cwd):
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit('%s failed (exit %d):\n%s%s' % (' '.join(cmd), r.returncode, r.stdout, r.stderr))
    return r


SPECK_PIXELS = 4  # an 8-connected blob of ink this small is a speck, not a stroke
SPECKLE_TOLERANCE = 0.005  # a band is noisier than the nearest by more than 0.5% of its ink


def band_figures(ink, w, rows):
    """spacing (px per stroke, rows and columns together), speckle share, ink share."""
    crossings = pixels = 0
    lines = [[ink[y * w + x] for x in range(w)] for y in rows]
    lines += [[ink[y * w + x] for y in rows] for x in range(w)]
    for line in lines:
        crossings += sum(a != b for a, b in zip(line, line[1:]))
        pixels += len(line)
    # 8-connected blobs of ink inside the band; the pixels in specks.
    y0, y1 = rows[0], rows[-1] + 1
    seen = set()
    inked = speck = 0
    for y in rows:
        for x in range(w):
            if not ink[y * w + x] or (x, y) in seen:
                continue
            blob, stack = 0, [(x, y)]
            seen.add((x, y))
            while stack:
                cx, cy = stack.pop()
                blob += 1
                for dy in (-1, 0, 1):
                    for dx in (-1, 0, 1):
                        nx, ny = cx + dx, cy + dy
                        if 0 <= nx < w and y0 <= ny < y1 and ink[ny * w + nx] and (nx, ny) not in seen:
                            seen.add((nx, ny))
                            stack.append((nx, ny))
            inked += blob
            speck += blob if blob <= SPECK_PIXELS else 0
    spacing = 2.0 * pixels / crossings if crossings else float('inf')
    return spacing, speck / inked if inked else 0.0, inked / (w * len(rows))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--inkpass', default='build/release/src/app/inkpass')
    ap.add_argument('--workdir', default='/tmp/hatch-density')
    ap.add_argument('--size', default='640x480')
    ap.add_argument('--bands', type=int, default=8)
    ap.add_argument('--repeat', default='0.5', help='uv and object space: TAM tiles per scene unit')
    ap.add_argument('--ink-below', type=int, default=192,
                    help='a pixel whose 8-bit code is below this is ink (strokes are anti-aliased)')
    args = ap.parse_args()
    inkpass = os.path.abspath(args.inkpass)
    os.makedirs(args.workdir, exist_ok=True)
    with open(os.path.join(args.workdir, 'ground.obj'), 'w') as f:
        f.write(GROUND_OBJ)
    run([inkpass, 'render', 'ground.obj', '-o', 'ground.####.exr', '--size', args.size, '--spp', '1',
         '--aovs', 'default,pref', '--camera-position', '0,1,0', '--camera-lookat', '0,0.72,-10',
         '--fov', '60'], args.workdir)
    # The plane's rows: from the horizon (the first row the render's alpha covers in the middle
    # column) down.
    alpha_png = os.path.join(args.workdir, 'alpha.png')
    run([inkpass, 'convert', 'ground.0001.exr', alpha_png, '--channels', 'A', '--data'], args.workdir)
    aw, ah, ac, alpha = read_png(alpha_png)
    top = min(y for y in range(ah) if alpha[(y * aw + aw // 2) * ac + ac - 1] > 128)
    env_off = dict(os.environ, INKPASS_TAM_CACHE=os.environ.get('INKPASS_TAM_CACHE', 'off'))
    summary = []
    print('| space | band (rows, near first) | spacing px | speckle | ink |')
    print('|---|---|---|---|---|')
    for space in ('screen', 'uv', 'object'):
        graph = os.path.join(args.workdir, space + '.jsonc')
        with open(graph, 'w') as f:
            f.write(GRAPH % {'space': space, 'repeat': args.repeat})
        r = subprocess.run([inkpass, 'comp', graph], cwd=args.workdir, capture_output=True, text=True, env=env_off)
        if r.returncode != 0:
            sys.exit('inkpass comp %s failed (exit %d):\n%s%s' % (graph, r.returncode, r.stdout, r.stderr))
        w, h, channels, pixels = read_png(os.path.join(args.workdir, space + '.0001.png'))
        ink = [pixels[i * channels] < args.ink_below for i in range(w * h)]
        band_h = (h - top) // args.bands
        figures = []
        for b in range(args.bands):
            y1 = h - b * band_h
            rows = range(y1 - band_h, y1)
            spacing, speckle, inked = band_figures(ink, w, rows)
            figures.append((spacing, speckle))
            print('| %s | %d: %d-%d | %.1f | %.1f%% | %.1f%% |' % (space, b + 1, rows[0], rows[-1], spacing,
                                                                100 * speckle, 100 * inked))
        near_spacing, near_speckle = figures[0]
        spread = max(max(s / near_spacing, near_spacing / s) for s, _ in figures)
        noisier = sum(1 for _, k in figures[1:] if k > near_speckle + SPECKLE_TOLERANCE)
        summary.append('%s: spacing within a factor of %.2f of the nearest band (target 1.5); %d of %d bands '
                       'noisier than the nearest (target 0)' % (space, spread, noisier, args.bands - 1))
    print()
    for line in summary:
        print(line)
    return 0


if __name__ == '__main__':
    sys.exit(main())
