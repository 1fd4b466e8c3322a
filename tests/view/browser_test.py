#!/usr/bin/env python3
"""Real-browser test of `inkpass view`: the page in headless Chromium against the real server.

    python3 tests/view/browser_test.py --inkpass build/release/src/app/inkpass \
        --source-dir . --workdir /tmp/view-test [--screenshot out.png]

Needs Debian's python3-selenium, /usr/bin/chromium and /usr/bin/chromedriver; without them it
prints `SKIP: ...` and exits 77 (CTest's SKIP_RETURN_CODE). Exit 0: every check passed; 1: a
check failed (the message says which); 2: a usage error.
"""
import base64
import difflib
import json
import math
import os
import re
import struct
import subprocess
import sys
import time
import urllib.error
import urllib.parse
import urllib.request
import zlib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from view_harness import Failure, Server, click_id, browser_test_main, log, set_log_prefix, start_browser  # noqa: E402

set_log_prefix('browser_test: ')


# ------------------------------------------------------------------ a small PNG reader
def read_png(path):
    """Returns (width, height, channels, bytes) of an 8-bit non-interlaced grey/RGB/RGBA PNG."""
    data = open(path, 'rb').read()
    if data[:8] != b'\x89PNG\r\n\x1a\n':
        raise Failure('%s is not a PNG' % path)
    pos, idat, ihdr = 8, [], None
    while pos < len(data):
        length, ctype = struct.unpack('>I4s', data[pos:pos + 8])
        chunk = data[pos + 8:pos + 8 + length]
        crc = struct.unpack('>I', data[pos + 8 + length:pos + 12 + length])[0]
        if zlib.crc32(ctype + chunk) & 0xffffffff != crc:
            raise Failure('%s: bad CRC in chunk %r' % (path, ctype))
        if ctype == b'IHDR':
            ihdr = struct.unpack('>IIBBBBB', chunk)
        elif ctype == b'IDAT':
            idat.append(chunk)
        elif ctype == b'IEND':
            break
        pos += 12 + length
    if not ihdr:
        raise Failure('%s: no IHDR' % path)
    w, h, depth, color, _comp, _filt, interlace = ihdr
    channels = {0: 1, 2: 3, 4: 2, 6: 4}.get(color)
    if depth != 8 or channels is None or interlace != 0:
        raise Failure('%s: only 8-bit non-interlaced grey/RGB/RGBA PNGs are read here (depth %d, colour type %d, '
                      'interlace %d)' % (path, depth, color, interlace))
    raw = zlib.decompress(b''.join(idat))
    stride = w * channels
    out = bytearray(h * stride)
    prev = bytearray(stride)
    bpp = channels
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        if f == 1:
            for i in range(bpp, stride):
                line[i] = (line[i] + line[i - bpp]) & 255
        elif f == 2:
            for i in range(stride):
                line[i] = (line[i] + prev[i]) & 255
        elif f == 3:
            for i in range(stride):
                left = line[i - bpp] if i >= bpp else 0
                line[i] = (line[i] + ((left + prev[i]) >> 1)) & 255
        elif f == 4:
            for i in range(stride):
                a = line[i - bpp] if i >= bpp else 0
                b = prev[i]
                c = prev[i - bpp] if i >= bpp else 0
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pred) & 255
        elif f != 0:
            raise Failure('%s: bad filter type %d in row %d' % (path, f, y))
        out[y * stride:(y + 1) * stride] = line
        prev = line
    return w, h, channels, bytes(out)


def http(url, token=None, headers=None, method='GET', body=None):
    """Returns (status, headers, body bytes) without raising on HTTP errors."""
    h = dict(headers or {})
    if token:
        h['X-Inkpass-Token'] = token
    data = None
    if body is not None:
        data = json.dumps(body).encode()
        h['Content-Type'] = 'application/json'
    req = urllib.request.Request(url, data=data, headers=h, method=method)
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            return r.status, r.headers, r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.headers, e.read()


# ------------------------------------------------------------------ the test
def check(cond, msg):
    if not cond:
        raise Failure(msg)


def wait_for(what, fn, timeout, interval=0.05):
    end = time.time() + timeout
    last = None
    while time.time() < end:
        try:
            last = fn()
        except Exception as e:  # a stale element while the page re-renders, etc.
            last = e
            last_ok = False
        else:
            last_ok = bool(last)
        if last_ok:
            return last
        time.sleep(interval)
    raise Failure('timed out after %.0f s waiting for %s (last: %r)' % (timeout, what, last))


def prepare(args):
    src, work, inkpass = args.source_dir, args.workdir, args.inkpass
    os.makedirs(work, exist_ok=True)
    exr_pattern = os.path.join(work, 'still_life.####.exr')
    cmd = [inkpass, 'render', os.path.join(src, 'samples', 'scenes', 'still_life.gltf'), '-o', exr_pattern,
           '--size', '320x240', '--spp', '1']
    log('rendering: ' + ' '.join(cmd))
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    check(r.returncode == 0, 'inkpass render failed (exit %d):\n%s%s' % (r.returncode, r.stdout, r.stderr))
    text = open(os.path.join(src, 'samples', 'graphs', 'toon.jsonc'), encoding='utf-8').read()
    for old, new in [('"../../out/sample/still_life.####.exr"', json.dumps(exr_pattern)),
                     ('"../../out/sample/toon.####.png"', json.dumps(os.path.join(work, 'toon.####.png')))]:
        check(old in text, 'samples/graphs/toon.jsonc no longer has the path %s: update this test' % old)
        text = text.replace(old, new)
    graph = os.path.join(work, 'toon.jsonc')
    with open(graph, 'w', encoding='utf-8') as f:
        f.write(text)
    return graph


def body_data(d, key):
    return d.execute_script('return document.body.dataset[arguments[0]] || null', key)


def image_version(d):
    return int(body_data(d, 'imageVersion') or 0)


def wait_new_image(d, after, what, timeout=60, must_contain=None):
    def ok():
        v = image_version(d)
        if v <= after:
            return None
        params = body_data(d, 'imageParams') or ''
        if must_contain and any(s not in params.split('&') for s in must_contain):
            return None
        return v
    v = wait_for(what, ok, timeout)
    return v


# Reads the canvas where the image is shown (at 1:1: one canvas pixel per image pixel) into
# window.__inkpassPixels[name] and returns [width, height, hash].
READ_CANVAS_JS = r"""
const name = arguments[0];
const c = document.getElementById('viewer');
const z = parseFloat(c.dataset.zoom), px = Math.round(parseFloat(c.dataset.panX)), py = Math.round(parseFloat(c.dataset.panY));
const params = new URLSearchParams(document.body.dataset.imageParams || '');
const rx = +params.get('x'), ry = +params.get('y'), rw = +params.get('w'), rh = +params.get('h');
const x0 = Math.max(0, px + rx), y0 = Math.max(0, py + ry);
const x1 = Math.min(c.width, px + rx + rw), y1 = Math.min(c.height, py + ry + rh);
const data = c.getContext('2d').getImageData(x0, y0, x1 - x0, y1 - y0).data;
window.__inkpassPixels = window.__inkpassPixels || {};
window.__inkpassPixels[name] = data;
let h = 2166136261;
for (let i = 0; i < data.length; i++) { h ^= data[i]; h = Math.imul(h, 16777619) >>> 0; }
return {zoom: z, x: x0 - px, y: y0 - py, w: x1 - x0, h: y1 - y0, hash: h};
"""

DIFF_CANVAS_JS = r"""
const a = window.__inkpassPixels[arguments[0]], b = window.__inkpassPixels[arguments[1]];
if (!a || !b || a.length !== b.length) return -1;
let n = 0;
for (let i = 0; i < a.length; i += 4) if (a[i] !== b[i] || a[i+1] !== b[i+1] || a[i+2] !== b[i+2]) n++;
return n;
"""

# RGB of the stored canvas pixels, as base64 (for a comparison with /api/image in Python).
CANVAS_RGB_JS = r"""
const a = window.__inkpassPixels[arguments[0]];
let s = '';
for (let i = 0; i < a.length; i += 4) s += String.fromCharCode(a[i], a[i+1], a[i+2]);
return btoa(s);
"""


def run(args, chromium, chromedriver):
    import base64
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys
    from selenium.webdriver.common.action_chains import ActionChains

    graph = prepare(args)
    server = Server(args.inkpass, graph, args.workdir)
    driver = None
    try:
        url = server.url(20)
        log('server: ' + url)
        parsed = urllib.parse.urlparse(url)
        token = urllib.parse.parse_qs(parsed.query)['token'][0]
        base = '%s://%s' % (parsed.scheme, parsed.netloc)

        # 4. the token and the Host header guard every request
        st, _, _ = http(base + '/api/state', token)
        check(st == 200, 'GET /api/state with the token: HTTP %d, expected 200' % st)
        st, _, _ = http(base + '/api/state')
        check(st == 403, 'GET /api/state without the token: HTTP %d, expected 403' % st)
        st, _, _ = http(base + '/', None)
        check(st == 403, 'GET / without the token: HTTP %d, expected 403' % st)
        st, _, _ = http(base + '/api/state', 'not-the-token')
        check(st == 403, 'GET /api/state with a wrong token: HTTP %d, expected 403' % st)
        st, _, _ = http(base + '/api/state', token, headers={'Host': 'evil.example:%d' % parsed.port})
        check(st == 403, 'GET /api/state with the token but Host evil.example: HTTP %d, expected 403' % st)
        log('ok: 403 without the token, with a wrong token, with a wrong Host header')

        state = json.loads(http(base + '/api/state', token)[2])
        node_ids = [n['id'] for n in state['nodes']]
        check('ink' in node_ids, 'the state has no node "ink": %r; diagnostics: %r' % (node_ids, state.get('diagnostics')))
        sinks = [n['id'] for n in state['nodes'] if n.get('kind') == 'sink']
        check(sinks, 'the state has no sink (Write) node: %r' % node_ids)
        write_node = sinks[0]

        # 3. the page, its first image
        driver = start_browser(chromium, chromedriver)
        driver.get(url)
        wait_for('the first image (body[data-image-version] >= 1)', lambda: image_version(driver) >= 1, 90)
        log('ok: first image painted: ' + (body_data(driver, 'imageParams') or ''))
        if args.screenshot:
            time.sleep(0.3)
            driver.save_screenshot(args.screenshot)
            log('screenshot: ' + args.screenshot)

        # 5. view "ink", 1:1, read the canvas, set width_px to 4 as a user would, read again
        v = image_version(driver)
        click_id(driver, 'node-ink')
        v = wait_new_image(driver, v, 'an image of node ink', 60, ['node=ink'])
        click_id(driver, 'one-to-one')
        try:
            v = wait_new_image(driver, v, 'the 1:1 image', 5, ['node=ink', 'scale=1'])
        except Failure:
            pass  # already 1:1 and the whole image shown: the same request, nothing new to fetch
        before = driver.execute_script(READ_CANVAS_JS, 'before')
        check(abs(before['zoom'] - 1) < 1e-9, 'the 1:1 button left the zoom at %r' % before['zoom'])
        check(before['w'] > 0 and before['h'] > 0, 'no image region is shown on the canvas: %r' % before)
        # the canvas shows the server's pixels: /api/image is unassociated RGBA (like a PNG), the
        # page draws it over black (as Nuke shows alpha): where A is 255 the canvas has the RGB
        # bit for bit, elsewhere the premultiplied colour RGB*A/255 (to the rounding, 1 code value)
        params = body_data(driver, 'imageParams')
        st, hdr, img = http(base + '/api/image?' + params, token)
        check(st == 200, 'GET /api/image?%s: HTTP %d %r' % (params, st, img[:300]))
        iw, ih = int(hdr['X-Image-Width']), int(hdr['X-Image-Height'])
        check('&scale=1' in '&' + params and (iw, ih) == (before['w'], before['h']),
              'the 1:1 view shows %r, /api/image?%s is %dx%d: cannot compare the canvas pixels' % (before, params, iw, ih))
        canvas_rgb = base64.b64decode(driver.execute_script(CANVAS_RGB_JS, 'before'))
        opaque = bad_opaque = bad_other = 0
        first_bad = None
        for p in range(iw * ih):
            r, g, b, a = img[4 * p:4 * p + 4]
            c = canvas_rgb[3 * p:3 * p + 3]
            if a == 255:
                opaque += 1
                if c != bytes((r, g, b)):
                    bad_opaque += 1
                    first_bad = first_bad or (p % iw, p // iw, (r, g, b, a), tuple(c))
            elif any(abs(cv - sv * a / 255.0) > 1.0 for cv, sv in zip(c, (r, g, b))):
                bad_other += 1
                first_bad = first_bad or (p % iw, p // iw, (r, g, b, a), tuple(c))
        check(opaque > 0, '/api/image?%s has no pixel with alpha 255' % params)
        check(bad_opaque == 0 and bad_other == 0,
              'the canvas at 1:1 differs from /api/image in %d of %d opaque pixels and %d of %d others (over black); '
              'first (x, y, server RGBA, canvas RGB): %r' % (bad_opaque, opaque, bad_other, iw * ih - opaque, first_bad))
        log('ok: the canvas at 1:1 shows /api/image (%dx%d): %d opaque pixels bit for bit, %d others as RGB*A over '
            'black' % (iw, ih, opaque, iw * ih - opaque))
        # the ink is black (Outline's default), drawn over black where nothing else is: look at
        # its alpha, as a compositor would, to see the lines change
        driver.execute_script("const s = document.getElementById('channel'); s.value = 'A';"
                              "s.dispatchEvent(new Event('change'));")
        v = wait_new_image(driver, v, 'the alpha of node ink', 60, ['node=ink', 'channel=A'])
        before = driver.execute_script(READ_CANVAS_JS, 'before')
        field = wait_for('#param-width_px', lambda: driver.find_element(By.ID, 'param-width_px'), 10)
        old_value = field.get_attribute('value')
        check(old_value and float(old_value) != 4, '#param-width_px shows %r before the edit' % old_value)
        field.clear()
        field.send_keys('4', Keys.ENTER)
        v = wait_new_image(driver, v, 'a new image after width_px=4', 60, ['node=ink', 'channel=A'])
        # the panels are updated in place after an edit: the field is the same element, focused
        time.sleep(0.3)
        check(driver.execute_script('return arguments[0].isConnected && document.activeElement === arguments[0]', field),
              '#param-width_px was replaced or lost the focus after the edit')
        wait_for('the state to have the edit ink.width_px=4',
                 lambda: any(e['node'] == 'ink' and e['param'] == 'width_px' and e['value'] == 4
                             for e in json.loads(http(base + '/api/state', token)[2]).get('edits', [])), 10)
        # the image shown is of the edited graph: wait until the page has the new version's image
        time.sleep(0.4)
        after = driver.execute_script(READ_CANVAS_JS, 'after')
        changed = driver.execute_script(DIFF_CANVAS_JS, 'before', 'after')
        check(changed > 0, 'the canvas did not change after width_px 2 -> 4 (before %r, after %r, %d pixels differ)'
              % (before, after, changed))
        log('ok: width_px %s -> 4 changed %d canvas pixels' % (old_value, changed))
        row = driver.find_element(By.ID, 'row-width_px')
        check('edited' in (row.get_attribute('class') or ''), 'the width_px row is not marked edited')
        check(driver.find_element(By.ID, 'save').is_enabled(), '#save is not enabled with an unsaved edit')
        cmd_text = driver.find_element(By.ID, 'command-text').get_attribute('value')
        check('ink.width_px=4' in cmd_text, '#command-text does not show the edit: %r' % cmd_text)

        # 6. the batch render of the same edit equals the viewer's image of the Write node
        batch = os.path.join(args.workdir, 'batch.####.png')
        cmd = [args.inkpass, 'comp', graph, '--set', 'ink.width_px=4', '--set', '%s.path=%s' % (write_node, batch)]
        log('batch: ' + ' '.join(cmd))
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        check(r.returncode == 0, 'inkpass comp failed (exit %d):\n%s%s' % (r.returncode, r.stdout, r.stderr))
        png = os.path.join(args.workdir, 'batch.0001.png')
        check(os.path.exists(png), 'inkpass comp wrote no %s; stdout:\n%s' % (png, r.stdout))
        pw, ph, pc, pix = read_png(png)
        st2 = json.loads(http(base + '/api/state', token)[2])
        q = urllib.parse.urlencode({'node': write_node, 'port': '', 'frame': st2['frame'], 'channel': 'rgb',
                                    'x': 0, 'y': 0, 'w': st2['width'], 'h': st2['height'], 'scale': 1})
        st, hdr, img = http(base + '/api/image?' + q, token)
        check(st == 200, 'GET /api/image?%s: HTTP %d %r' % (q, st, img[:300]))
        iw, ih = int(hdr['X-Image-Width']), int(hdr['X-Image-Height'])
        check((iw, ih) == (pw, ph), 'the viewer\'s image of %s is %dx%d, the batch PNG %dx%d' % (write_node, iw, ih, pw, ph))
        check(len(img) == iw * ih * 4, '/api/image sent %d bytes for %dx%d RGBA8' % (len(img), iw, ih))
        if pc == 4:
            view_px, what = img, 'RGBA'
        elif pc == 3:
            view_px, what = bytes(b for i, b in enumerate(img) if i % 4 != 3), 'RGB'
        else:
            raise Failure('the batch PNG has %d channels; expected RGB or RGBA' % pc)
        if view_px != pix:
            diffs = [i for i in range(0, len(pix), pc) if pix[i:i + pc] != view_px[i:i + pc]]
            i = diffs[0]
            raise Failure('the batch PNG differs from /api/image of %s in %d of %d pixels; first at (%d,%d): png %r, '
                          'viewer %r' % (write_node, len(diffs), pw * ph, (i // pc) % pw, (i // pc) // pw,
                                         list(pix[i:i + pc]), list(view_px[i:i + pc])))
        log('ok: the batch PNG (%dx%d %s) equals /api/image of %s bit for bit' % (pw, ph, what, write_node))

        # 6b. Chromium's own PNG decoder reads the file inkpass's parallel encoder wrote (one
        # zlib stream stitched from strips): the same pixels. A canvas keeps colour
        # premultiplied, so colour is compared where alpha is 255; alpha everywhere.
        url = 'data:image/png;base64,' + base64.b64encode(open(png, 'rb').read()).decode()
        decoded = driver.execute_async_script("""
            const [url, done] = arguments;
            const img = new Image();
            img.onerror = () => done({error: 'the browser cannot decode the PNG'});
            img.onload = () => {
              const c = document.createElement('canvas');
              c.width = img.naturalWidth; c.height = img.naturalHeight;
              const g = c.getContext('2d');
              g.drawImage(img, 0, 0);
              const d = g.getImageData(0, 0, c.width, c.height).data;
              let s = '';
              for (let i = 0; i < d.length; i += 8192)
                s += String.fromCharCode.apply(null, d.subarray(i, i + 8192));
              done({w: c.width, h: c.height, rgba: btoa(s)});
            };
            img.src = url;""", url)
        check('error' not in decoded, decoded.get('error', ''))
        check((decoded['w'], decoded['h']) == (pw, ph),
              'Chromium decodes the PNG as %dx%d, it is %dx%d' % (decoded['w'], decoded['h'], pw, ph))
        browser_px = base64.b64decode(decoded['rgba'])
        bad = 0
        for i in range(pw * ph):
            b = browser_px[4 * i:4 * i + 4]
            f = pix[pc * i:pc * i + pc] + (b'\xff' if pc == 3 else b'')
            if b[3] != f[3] or (f[3] == 255 and b[:3] != f[:3]):
                bad += 1
        check(bad == 0, 'Chromium decodes %d of %d pixels of the batch PNG differently' % (bad, pw * ph))
        log('ok: Chromium decodes the batch PNG to the same pixels')

        # 7. the pixel probe under the cursor
        canvas = driver.find_element(By.ID, 'viewer')
        ActionChains(driver).move_to_element(canvas).perform()   # the centre: the image at 1:1 is centred
        ActionChains(driver).move_by_offset(3, 2).perform()
        ink = next(n for n in st2['nodes'] if n['id'] == 'ink')
        chans = (ink['outputs'][0]['channels'] if ink.get('outputs') else []) or ['R', 'G', 'B']

        def probe_ok():
            t = driver.find_element(By.ID, 'probe').text
            if not re.search(r'x \d+\s+y \d+', t):
                return None
            if not all(re.search(r'(^|\s)%s -?[0-9.]' % re.escape(c), t) for c in chans):
                return None
            return t
        t = wait_for('#probe to show x, y and the channels %r' % chans, probe_ok, 10)
        log('ok: probe: ' + t)

        # 8. Save writes only the edited value into the file
        old_text = open(graph, encoding='utf-8').read()
        click_id(driver, 'save')
        wait_for('#save-result to say Saved', lambda: driver.find_element(By.ID, 'save-result').text.startswith('Saved'), 20)
        new_text = open(graph, encoding='utf-8').read()
        check(new_text != old_text, 'Save did not change %s' % graph)
        a, b = 0, 0
        while a < len(old_text) and a < len(new_text) and old_text[a] == new_text[a]:
            a += 1
        e_old, e_new = len(old_text), len(new_text)
        while e_old > a and e_new > a and old_text[e_old - 1] == new_text[e_new - 1]:
            e_old -= 1
            e_new -= 1
        num = re.compile(r'[-+0-9.eE]')
        while a > 0 and num.match(old_text[a - 1]):
            a -= 1
        while e_old < len(old_text) and num.match(old_text[e_old]):
            e_old += 1
            e_new += 1
        old_mid, new_mid = old_text[a:e_old], new_text[a:e_new]
        ok = (re.fullmatch(r'-?[0-9.]+(e[-+]?\d+)?', old_mid or 'x') and re.fullmatch(r'-?[0-9.]+(e[-+]?\d+)?', new_mid or 'x')
              and float(new_mid) == 4 and float(old_mid) == float(old_value)
              and re.search(r'"width_px"\s*:\s*$', old_text[:a]))
        if not ok:
            diff = ''.join(difflib.unified_diff(old_text.splitlines(True), new_text.splitlines(True), 'before', 'after'))
            raise Failure('Save changed more than the number of width_px (%r -> %r):\n%s' % (old_mid, new_mid, diff))
        log('ok: Save changed only width_px: %s -> %s' % (old_mid, new_mid))
        wait_for('#save to be disabled after the save', lambda: not driver.find_element(By.ID, 'save').is_enabled(), 5)

        # 9. an edit on disk reloads the page. The file is first left empty, as an editor that
        # truncates before it writes leaves it for a moment: the page says the graph did not load,
        # and once the file is whole again it shows the same node and its parameters.
        edited = re.sub(r'("width_px"\s*:\s*)4(\.0*)?\b', r'\g<1>1', new_text, count=1)
        check(edited != new_text, 'could not find "width_px": 4 in the saved file')
        viewed_before = driver.find_element(By.ID, 'view-node').get_attribute('value')
        open(graph, 'w', encoding='utf-8').close()
        wait_for('#viewer-message to say the emptied graph did not load',
                 lambda: 'did not load' in driver.find_element(By.ID, 'viewer-message').text, 10)
        with open(graph, 'w', encoding='utf-8') as f:
            f.write(edited)
        t0 = time.time()

        def reloaded():
            val = driver.find_element(By.ID, 'param-width_px').get_attribute('value')
            return val if val and float(val) == 1 else None
        wait_for('#param-width_px to show 1 after the file was edited on disk', reloaded, 10)
        log('ok: the page reloaded the edited file in %.2f s' % (time.time() - t0))
        viewed_after = driver.find_element(By.ID, 'view-node').get_attribute('value')
        check(viewed_after == viewed_before,
              'the viewed node changed from %s to %s across the empty file' % (viewed_before, viewed_after))
        log('ok: an emptied file was reported, and the page came back to %s and its parameters' % viewed_after)

        # 10. Shift+click on a node selects it for editing and keeps the viewed node
        viewed = driver.find_element(By.ID, 'view-node').get_attribute('value')
        other = next(i for i in node_ids if i != viewed)
        v, t_v = image_version(driver), time.time()
        while time.time() - t_v < 0.8:   # the images of the reload above have arrived
            time.sleep(0.1)
            if image_version(driver) != v:
                v, t_v = image_version(driver), time.time()
        ActionChains(driver).key_down(Keys.SHIFT).click(driver.find_element(By.ID, 'node-' + other)).key_up(Keys.SHIFT).perform()
        wait_for('the parameters of %s after Shift+click' % other,
                 lambda: driver.find_element(By.CSS_SELECTOR, '#params .node-head .title').text.startswith(other), 5)
        time.sleep(0.4)
        now_viewed = driver.find_element(By.ID, 'view-node').get_attribute('value')
        check(now_viewed == viewed, 'Shift+click on %s changed the viewed node %s -> %s' % (other, viewed, now_viewed))
        check(image_version(driver) == v, 'Shift+click on %s requested a new image' % other)
        check('selected' in (driver.find_element(By.ID, 'node-' + other).get_attribute('class') or ''),
              'node %s is not marked selected after Shift+click' % other)
        hint = driver.find_element(By.ID, 'graph-hint').text
        check('Shift' in hint, 'the graph header does not mention Shift+click: %r' % hint)
        click_id(driver, 'node-' + other)
        wait_new_image(driver, v, 'an image of %s after a plain click' % other, 60, ['node=' + other])
        log('ok: Shift+click selected %s and kept viewing %s; a click views it' % (other, viewed))

        # 11. zoomed out (the wheel), the page asks for the image at the size it shows: scale
        # 1/zoom (to 1/64), and the server sends ceil(w / scale) x ceil(h / scale) pixels
        v = image_version(driver)
        driver.execute_script("document.getElementById('viewer').dispatchEvent(new WheelEvent('wheel', "
                              "{deltaY: 700, clientX: 300, clientY: 300, bubbles: true, cancelable: true}));")
        wait_for('an image requested at a scale above 1 after zooming out',
                 lambda: image_version(driver) > v and
                 float(urllib.parse.parse_qs(body_data(driver, 'imageParams')).get('scale', ['1'])[0]) > 1, 30)
        params = urllib.parse.parse_qs(body_data(driver, 'imageParams'))
        zoom = float(driver.find_element(By.ID, 'viewer').get_attribute('data-zoom'))
        scale = float(params['scale'][0])
        wanted = round(64 / zoom) / 64
        snapped = [s for s in (1.5, 2, 3, 4, 6, 8) if s <= wanted <= s * 1.1]
        check(zoom < 1 and abs(scale - (snapped[0] if snapped else wanted)) <= 1e-9,
              'zoom %r asked for scale %r, not 1/zoom to 1/64 (or an engine scale up to 10%% below it)'
              % (zoom, scale))
        st, hdr, img = http(base + '/api/image?' + body_data(driver, 'imageParams'), token)
        check(st == 200, 'GET /api/image at scale %r: HTTP %d %r' % (scale, st, img[:300]))
        w, h = int(params['w'][0]), int(params['h'][0])
        iw, ih = int(hdr['X-Image-Width']), int(hdr['X-Image-Height'])
        check((iw, ih) == (math.ceil(w / scale), math.ceil(h / scale)),
              'the proxy of a %dx%d region at scale %r is %dx%d' % (w, h, scale, iw, ih))
        check('proxy' in driver.find_element(By.ID, 'view-info').text,
              '#view-info does not say proxy: %r' % driver.find_element(By.ID, 'view-info').text)
        # the engine computed it at the largest of 1, 1.5, 2, 3, 4, 6, 8 in the scale (graph/proxy.h)
        engine = max(p for p in (1, 1.5, 2, 3, 4, 6, 8) if p <= scale + 1e-9)
        check(float(hdr.get('X-Proxy', '0')) == engine,
              'scale %r was computed at 1/%s, not 1/%g' % (scale, hdr.get('X-Proxy'), engine))
        if engine > 1:
            wait_for('#view-info saying the engine proxy',
                     lambda: ('computed at 1/%g' % engine) in driver.find_element(By.ID, 'view-info').text, 10)
        log('ok: zoomed out to %.3f, the page asked for scale %r and got %dx%d for %dx%d' % (zoom, scale, iw, ih, w, h))

        errors = [e for e in driver.get_log('browser') if e.get('level') == 'SEVERE' and e.get('source') == 'javascript']
        check(not errors, 'JavaScript errors in the page: %r' % errors)
    finally:
        if driver is not None:
            try:
                driver.quit()
            except Exception:
                pass
        code = server.stop()
        log('inkpass view stopped (exit %s)' % code)


if __name__ == '__main__':
    sys.exit(browser_test_main(__doc__, run, 'INKPASS_BROWSER_TEST_REEXEC', 'browser_test'))
