#!/usr/bin/env python3
"""Latency of `inkpass view` in a real browser: process start to first image, and parameter
change to painted image, as the page receives user input.

    /usr/bin/python3 tests/view/latency_bench.py --inkpass build/release/src/app/inkpass \
        --source-dir . --workdir /tmp/view-latency [--changes 50] [--size 1920x1080] [--threads 2] \
        [--view out|edited]

It renders samples/scenes/still_life.gltf once (--size, spp 1) into WORKDIR, copies
samples/graphs/toon.jsonc there pointed at it, starts `inkpass view` (INKPASS_THREADS=THREADS)
and opens the page in headless Chromium (window 1920x1200). Then, for CelShade cel.softness,
Outline ink.width_px and Hatch hatch.repeat, it makes N changes to distinct values through the
number field
#param-NAME (value set, then the 'input' and 'change' events watchTyping() listens to), first
with the image fitted (the page requests a proxy, scale 2/4/8), then at 1:1 (the page requests
the visible region at scale 1). With --view out (the default, the realistic case) the viewer
stays on the final Write node `out` and the edited node is selected with Shift+click in the
graph (select for editing, keep the view); with --view edited it is selected with a plain click,
which views it too (the page's old only way).

A change's latency: performance.now() in the page at the dispatch of the events, to the first
requestAnimationFrame after body[data-image-version] changed for an image whose GET /api/image
started after the change's POST /api/param returned (Resource Timing), observed by a
MutationObserver installed before the page's script runs (CDP
Page.addScriptToEvaluateOnNewDocument; nothing is added to the page's files). Before each
change the page is idle: no image painted for 600 ms and no /api/ request but the periodic
/api/version ended for 300 ms.

It is a benchmark: it asserts no timing. Exit 0 when it ran, 77 (SKIP) without selenium,
chromium or chromedriver, 1 when something broke (server exit, page error, timeouts), 2 on
a usage error.
"""
import argparse
import datetime
import json
import os
import platform
import re
import subprocess
import sys
import time
import urllib.parse

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from view_harness import Failure, Server, click_id, find_browser, import_selenium, log, set_log_prefix  # noqa: E402

set_log_prefix('latency_bench: ')


# ------------------------------------------------------------------ statistics
def percentile(xs, p):
    """Linear interpolation between closest ranks (numpy's default)."""
    xs = sorted(xs)
    if not xs:
        return float('nan')
    k = (len(xs) - 1) * p / 100.0
    lo = int(k)
    hi = min(lo + 1, len(xs) - 1)
    return xs[lo] + (xs[hi] - xs[lo]) * (k - lo)


def median(xs):
    return percentile(xs, 50)


def fmt_ms(x):
    if x != x:  # NaN
        return '–'
    return '%.0f' % x if abs(x) >= 100 else '%.1f' % x


# ------------------------------------------------------------------ preparation
def wait_for_binary(path, timeout=180):
    """Another engineer may be rebuilding the binary: wait for it to be there again."""
    end = time.time() + timeout
    while not os.access(path, os.X_OK):
        if time.time() > end:
            raise Failure('%s is not an executable (waited %d s)' % (path, timeout))
        log('%s is missing (a rebuild?): waiting 30 s' % path)
        time.sleep(30)


def prepare(args):
    src, work, inkpass = args.source_dir, args.workdir, args.inkpass
    os.makedirs(work, exist_ok=True)
    exr_pattern = os.path.join(work, 'still_life.####.exr')
    exr = os.path.join(work, 'still_life.0001.exr')
    if os.path.exists(exr):
        log('using the existing render %s' % exr)
    else:
        cmd = [inkpass, 'render', os.path.join(src, 'samples', 'scenes', 'still_life.gltf'), '-o', exr_pattern,
               '--size', args.size, '--spp', '1']
        log('rendering: ' + ' '.join(cmd))
        for attempt in range(2):
            wait_for_binary(inkpass)
            r = subprocess.run(cmd, capture_output=True, text=True, timeout=1200)
            if r.returncode == 0:
                break
            if attempt == 0:
                log('inkpass render failed (exit %d): retrying in 30 s' % r.returncode)
                time.sleep(30)
        else:
            raise Failure('inkpass render failed (exit %d):\n%s%s' % (r.returncode, r.stdout, r.stderr))
        if not os.path.exists(exr):
            raise Failure('inkpass render wrote no %s' % exr)
    text = open(os.path.join(src, 'samples', 'graphs', 'toon.jsonc'), encoding='utf-8').read()
    for old, new in [('"../../out/sample/still_life.####.exr"', json.dumps(exr_pattern)),
                     ('"../../out/sample/toon.####.png"', json.dumps(os.path.join(work, 'toon.####.png')))]:
        if old not in text:
            raise Failure('samples/graphs/toon.jsonc no longer has the path %s: update this benchmark' % old)
        text = text.replace(old, new)
    graph = os.path.join(work, 'toon.jsonc')
    with open(graph, 'w', encoding='utf-8') as f:
        f.write(text)
    return graph


# ------------------------------------------------------------------ browser
# Installed before the page's own script (CDP): records every change of body[data-image-version]
# with performance.now(), the image query, #compute-ms, and the time of the next animation frame.
OBSERVER_JS = r"""
(function () {
  if (window.__lat) return;
  const L = window.__lat = { marks: [], lastV: null };
  new MutationObserver(function () {
    const b = document.body;
    if (!b) return;
    const v = b.dataset.imageVersion;
    if (v === undefined || v === L.lastV) return;
    L.lastV = v;
    const t = performance.now();
    const cm = document.getElementById('compute-ms');
    const m = { v: +v, t: t, params: b.dataset.imageParams || '', cms: cm ? cm.textContent : null, frame: null };
    L.marks.push(m);
    requestAnimationFrame(function () { m.frame = performance.now(); });
  }).observe(document, { subtree: true, attributes: true, attributeFilter: ['data-image-version'] });
})();
"""

ENTRY_FIELDS = ['name', 'initiatorType', 'startTime', 'fetchStart', 'requestStart', 'responseStart',
                'responseEnd', 'transferSize', 'encodedBodySize', 'duration']

ENTRIES_JS = r"""
const t0 = arguments[0];
return performance.getEntriesByType('resource').filter(function (e) {
  return e.startTime >= t0 && e.name.indexOf('/api/') >= 0;
}).map(function (e) {
  const o = {};
  for (const k of %s) o[k] = e[k];
  return o;
});
""" % json.dumps(ENTRY_FIELDS)

# One change: set the number field, dispatch 'input' (marks it typing) and 'change' (commits:
# watchTyping), then wait for an image and for the page to be idle again.
CHANGE_JS = r"""
const fieldId = arguments[0], value = arguments[1], timeoutMs = arguments[2];
const done = arguments[arguments.length - 1];
const L = window.__lat;
const field = document.getElementById(fieldId);
if (!L) { done({ error: 'the observer is not installed' }); return; }
if (!field) { done({ error: 'no #' + fieldId }); return; }
const fields = %s;
function entries(t0) {
  return performance.getEntriesByType('resource').filter(function (e) {
    return e.startTime >= t0 - 0.001 && e.name.indexOf('/api/') >= 0;
  }).map(function (e) { const o = {}; for (const k of fields) o[k] = e[k]; return o; });
}
const n0 = L.marks.length;
const before = field.value;
const t0 = performance.now();
field.value = String(value);
field.dispatchEvent(new Event('input', { bubbles: true }));
field.dispatchEvent(new Event('change', { bubbles: true }));
const tDispatched = performance.now();
function finish(extra) {
  const out = { t0: t0, tDispatched: tDispatched, before: before, marks: L.marks.slice(n0), entries: entries(t0) };
  for (const k in extra) out[k] = extra[k];
  done(out);
}
function check() {
  const now = performance.now();
  const marks = L.marks.slice(n0);
  const ents = entries(t0);
  const param = ents.find(function (e) { return e.name.indexOf('/api/param') >= 0; });
  let good = false;
  if (param) {
    for (const m of marks) {
      if (ents.some(function (e) { return e.name.indexOf('/api/image') >= 0 && e.startTime >= param.responseEnd - 0.5 && e.responseEnd <= m.t + 0.5; })) { good = true; break; }
    }
  }
  const last = marks.length ? marks[marks.length - 1] : null;
  const busyEnd = Math.max(0, ...ents.filter(function (e) { return e.name.indexOf('/api/version') < 0; }).map(function (e) { return e.responseEnd; }));
  if (good && last && last.frame !== null && now - last.t >= 600 && now - busyEnd >= 300) { finish({}); return; }
  if (now - t0 > timeoutMs) { finish({ timeout: true }); return; }
  setTimeout(check, 15);
}
setTimeout(check, 15);
""" % json.dumps(ENTRY_FIELDS)

# Waits until the page is idle: no image painted for 600 ms, no /api/ request (but /api/version)
# ended for 300 ms. Returns the last mark.
IDLE_JS = r"""
const timeoutMs = arguments[0];
const done = arguments[arguments.length - 1];
const L = window.__lat;
const t0 = performance.now();
function check() {
  const now = performance.now();
  const last = L.marks.length ? L.marks[L.marks.length - 1] : null;
  const ents = performance.getEntriesByType('resource').filter(function (e) {
    return e.name.indexOf('/api/') >= 0 && e.name.indexOf('/api/version') < 0;
  });
  const busyEnd = Math.max(0, ...ents.map(function (e) { return e.responseEnd; }));
  if (last && last.frame !== null && now - last.t >= 600 && now - busyEnd >= 300) { done(last); return; }
  if (now - t0 > timeoutMs) { done({ timeout: true, last: last }); return; }
  setTimeout(check, 20);
}
check();
"""


def start_browser(chromium, chromedriver, window):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for a in ['--headless=new', '--no-sandbox', '--disable-gpu', '--disable-dev-shm-usage',
              '--window-size=%d,%d' % window, '--force-device-scale-factor=1', '--no-first-run']:
        opts.add_argument(a)
    opts.set_capability('goog:loggingPrefs', {'browser': 'ALL'})
    d = webdriver.Chrome(service=Service(chromedriver), options=opts)
    d.set_script_timeout(300)
    return d


def marks(d):
    return d.execute_script('return window.__lat ? window.__lat.marks : []')


def wait_image(d, after_count, what, must_contain=(), timeout=120):
    """Waits for a mark after the first after_count ones whose query has every must_contain
    key=value; returns it."""
    end = time.time() + timeout
    while time.time() < end:
        ms = marks(d)
        for m in ms[after_count:]:
            parts = m['params'].split('&')
            if all(s in parts for s in must_contain) and m.get('frame') is not None:
                return m
        time.sleep(0.05)
    raise Failure('timed out after %d s waiting for %s' % (timeout, what))


def wait_idle(d, timeout_s=60):
    r = d.execute_async_script(IDLE_JS, timeout_s * 1000)
    if r and r.get('timeout'):
        raise Failure('the page did not become idle within %d s' % timeout_s)
    return r


def query_of(params):
    return dict(urllib.parse.parse_qsl(params, keep_blank_values=True))


def path_of(entry):
    p = urllib.parse.urlparse(entry['name']).path
    return p


# ------------------------------------------------------------------ the parameters
# (node, param, field values): distinct from each other, from the file's value and between the
# fit and the 1:1 runs (offset by half a step), inside the spec ranges of /api/state.
PARAMS = [
    ('cel', 'softness', 'CelShade', lambda i, half: 0.021 + 0.003 * i + (0.0015 if half else 0)),
    ('ink', 'width_px', 'Outline', lambda i, half: 1.01 + 0.05 * i + (0.025 if half else 0)),
    ('hatch', 'repeat', 'Hatch', lambda i, half: 1.01 + 0.04 * i + (0.02 if half else 0)),
]


def check_values(state, n):
    for node, param, _type, gen in PARAMS:
        nd = next((x for x in state['nodes'] if x['id'] == node), None)
        if nd is None:
            raise Failure('the graph has no node %s' % node)
        p = next((x for x in nd['params'] if x['name'] == param), None)
        if p is None:
            raise Failure('node %s has no param %s' % (node, param))
        vals = [round(gen(i, h), 6) for h in (False, True) for i in range(n)]
        lo = p['min'] if isinstance(p.get('min'), (int, float)) else float('-inf')
        hi = p['max'] if isinstance(p.get('max'), (int, float)) else float('inf')
        bad = [v for v in vals if not lo <= v <= hi]
        if bad:
            raise Failure('%s.%s: values %r outside the spec range %s..%s' % (node, param, bad[:3], lo, hi))
        if len(set(vals)) != len(vals) or any(abs(v - float(p['value'])) < 1e-9 for v in vals):
            raise Failure('%s.%s: the values are not distinct from each other and from %r' % (node, param, p['value']))
        log('%s.%s (%s): file value %r, default %r, range %s..%s; changes %g..%g'
            % (node, param, nd['type'], p['value'], p['default'], p['min'], p['max'], min(vals), max(vals)))


def analyse_change(r):
    """One change's figures, or None when no image of the change was painted."""
    t0 = r['t0']
    ents = r['entries']
    param = next((e for e in ents if path_of(e) == '/api/param'), None)
    if param is None:
        return None
    img = None
    mark = None
    for m in r['marks']:
        cand = [e for e in ents if path_of(e) == '/api/image' and e['startTime'] >= param['responseEnd'] - 0.5
                and e['responseEnd'] <= m['t'] + 0.5]
        if cand:
            img, mark = cand[0], m
            break
    if mark is None or mark.get('frame') is None:
        return None
    counts = {}
    for e in ents:
        counts[path_of(e)] = counts.get(path_of(e), 0) + 1
    stale = sum(1 for m in r['marks'] if m['t'] < mark['t'])
    try:
        cms = float(mark['cms'])
    except (TypeError, ValueError):
        cms = float('nan')
    return {
        'latency': mark['frame'] - t0,               # dispatch -> first frame after the draw
        'to_draw': mark['t'] - t0,                   # dispatch -> the canvas drawn
        'dispatch_to_post': param['startTime'] - t0,
        'post': param['responseEnd'] - param['startTime'],
        'post_ttfb': param['responseStart'] - param['startTime'],
        'post_to_get': img['startTime'] - param['responseEnd'],   # applyState() + setTimeout(0)
        'get_ttfb': img['responseStart'] - img['startTime'],      # server compute + headers
        'get_transfer': img['responseEnd'] - img['responseStart'],
        'get_bytes': img.get('encodedBodySize') or img.get('transferSize') or 0,
        'decode_draw': mark['t'] - img['responseEnd'],            # createImageBitmap, draw
        'to_frame': mark['frame'] - mark['t'],
        'compute_ms': cms,
        'counts': counts,
        'stale_images': stale,
        'params': mark['params'],
        'images_painted': len(r['marks']),
    }


def run_param(d, node, param, gen, n, half, label):
    field_id = 'param-' + param
    results, lost = [], 0
    for i in range(n):
        v = round(gen(i, half), 6)
        r = d.execute_async_script(CHANGE_JS, field_id, v, 120000)
        if r.get('error'):
            raise Failure('%s.%s: %s' % (node, param, r['error']))
        a = analyse_change(r)
        if r.get('timeout') or a is None:
            lost += 1
            log('  %s %s.%s=%g: no image of the change was painted within 120 s (%d marks, entries %r)'
                % (label, node, param, v, len(r['marks']), [path_of(e) for e in r['entries']]))
            wait_idle(d)
            continue
        a['value'] = v
        results.append(a)
    return results, lost


def summarize(results):
    def col(k):
        return [x[k] for x in results if x[k] == x[k]]
    lat = col('latency')
    s = {
        'n': len(results),
        'median': median(lat), 'p95': percentile(lat, 95), 'min': min(lat) if lat else float('nan'),
        'max': max(lat) if lat else float('nan'),
    }
    for k in ['to_draw', 'dispatch_to_post', 'post', 'post_ttfb', 'post_to_get', 'get_ttfb', 'get_transfer',
              'decode_draw', 'to_frame', 'compute_ms', 'get_bytes']:
        s[k] = median(col(k))
    paths = sorted({p for x in results for p in x['counts']})
    s['per_change'] = {p: sum(x['counts'].get(p, 0) for x in results) / max(1, len(results)) for p in paths}
    s['stale_images'] = sum(x['stale_images'] for x in results)
    s['images_per_change'] = sum(x['images_painted'] for x in results) / max(1, len(results))
    q = query_of(results[0]['params']) if results else {}
    s['scale'] = q.get('scale', '?')
    s['region'] = '%s,%s %sx%s' % (q.get('x'), q.get('y'), q.get('w'), q.get('h')) if q else '?'
    s['node'] = q.get('node', '?')
    return s


def machine():
    model = '?'
    try:
        for line in open('/proc/cpuinfo', encoding='utf-8', errors='replace'):
            if line.startswith('model name'):
                model = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    try:
        load = '%.2f %.2f %.2f' % os.getloadavg()
    except OSError:
        load = '?'
    return os.cpu_count(), model, load


VIEWED_JS = r"""
const s = document.getElementById('view-node');
const p = new URLSearchParams(document.body.dataset.imageParams || '');
const t = document.querySelector('#params .node-head .title');
return { viewed: s ? s.value : null, image_node: p.get('node'), editing: t ? t.firstChild.textContent : null };
"""


def select_for_edit(d, node, param, view):
    """Makes #param-PARAM of NODE editable: with view 'edited' by a click on the node (views it
    too), else by Shift+click on it while the viewer stays on VIEW (viewed before, by a click)."""
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.keys import Keys
    if view == 'edited':
        n0 = len(marks(d))
        click_id(d, 'node-' + node)
        wait_image(d, n0, 'an image of node %s' % node, ['node=' + node], 120)
    else:
        st = d.execute_script(VIEWED_JS)
        if st['viewed'] != view or st['image_node'] != view:
            n0 = len(marks(d))
            click_id(d, 'node-' + view)
            wait_image(d, n0, 'an image of node %s' % view, ['node=' + view], 120)
        wait_idle(d)
        el = d.find_element('id', 'node-' + node)
        ActionChains(d).key_down(Keys.SHIFT).click(el).key_up(Keys.SHIFT).perform()
        end = time.time() + 10
        while d.execute_script(VIEWED_JS)['editing'] != node:
            if time.time() > end:
                raise Failure('Shift+click on node %s did not select it for editing: %r' % (node, d.execute_script(VIEWED_JS)))
            time.sleep(0.05)
        st = d.execute_script(VIEWED_JS)
        if st['viewed'] != view or st['image_node'] != view:
            raise Failure('Shift+click on node %s changed the viewed node: %r (expected %s)' % (node, st, view))
    wait_idle(d)
    if d.execute_script('return !!document.getElementById(arguments[0])', 'param-' + param) is not True:
        raise Failure('#param-%s is not on the page after selecting %s' % (param, node))


def run(args, chromium, chromedriver):
    graph = prepare(args)
    window = (1920, 1200)
    log('starting Chromium (headless, window %dx%d)' % window)
    d = start_browser(chromium, chromedriver, window)
    server = None
    report = {}
    try:
        d.get('about:blank')
        d.execute_cdp_cmd('Page.addScriptToEvaluateOnNewDocument', {'source': OBSERVER_JS})
        wait_for_binary(args.inkpass)
        server = Server(args.inkpass, graph, args.workdir, args.threads)
        url, t_url = server.url_and_time(60)
        log('server: %s (%.0f ms after the process start)' % (url, (t_url - server.t_start) * 1000))
        t_get = time.time()
        d.get(url)
        first = wait_image(d, 0, 'the first image', timeout=120)
        origin = d.execute_script('return performance.timeOrigin')
        nav = d.execute_script('const n = performance.getEntriesByType("navigation")[0]; '
                               'return n ? {responseEnd: n.responseEnd, dcl: n.domContentLoadedEventEnd} : null')
        ents0 = d.execute_script(ENTRIES_JS, 0)
        first_img = next((e for e in ents0 if path_of(e) == '/api/image'), None)
        first_state = next((e for e in ents0 if path_of(e) == '/api/state'), None)
        t_first = (origin + first['frame']) / 1000.0
        q0 = query_of(first['params'])
        canvas = d.execute_script('const c = document.getElementById("viewer"); '
                                  'return {w: c.width, h: c.height, zoom: +c.dataset.zoom}')
        report['startup'] = {
            'url_ms': (t_url - server.t_start) * 1000,
            'get_ms': (t_get - server.t_start) * 1000,
            'nav_ms': (origin / 1000.0 - server.t_start) * 1000,
            'first_ms': (t_first - server.t_start) * 1000,
            'first_query': first['params'], 'first_scale': q0.get('scale'),
            'canvas': canvas,
            'first_compute_ms': first['cms'],
            'state_ms': (first_state['responseEnd'] - first_state['startTime']) if first_state else None,
            'image_ttfb': (first_img['responseStart'] - first_img['startTime']) if first_img else None,
            'image_transfer': (first_img['responseEnd'] - first_img['responseStart']) if first_img else None,
            'image_start': first_img['startTime'] if first_img else None,
            'page_loaded': nav,
            'paint_page_ms': first['frame'],
        }
        st = report['startup']
        log('first image painted %.0f ms after the process start (URL line at %.0f ms, navigation at %.0f ms, '
            'image painted %.0f ms after navigation); query %s; canvas %dx%d, zoom %.4f'
            % (st['first_ms'], st['url_ms'], st['nav_ms'], first['frame'], first['params'], canvas['w'],
               canvas['h'], canvas['zoom']))
        d.execute_script('performance.setResourceTimingBufferSize(1000000)')
        wait_idle(d)

        # the spec ranges from the state the page uses
        state = d.execute_async_script(
            'const done = arguments[arguments.length - 1];'
            'fetch("/api/state", {headers: {"X-Inkpass-Token": new URLSearchParams(location.search).get("token")}})'
            '.then(r => r.json()).then(done, e => done({error: String(e)}));')
        if 'nodes' not in state:
            raise Failure('could not read /api/state: %r' % state)
        check_values(state, args.changes)

        report['runs'] = []
        for mode in ['fit', '1:1']:
            if mode == '1:1':
                n0 = len(marks(d))
                click_id(d, 'one-to-one')
                try:
                    wait_image(d, n0, 'the 1:1 image', ['scale=1'], 60)
                except Failure:
                    pass  # already at scale 1
                wait_idle(d)
            for node, param, ntype, gen in PARAMS:
                select_for_edit(d, node, param, args.view)
                log('%s: %d changes of %s.%s (%s)...' % (mode, args.changes, node, param, ntype))
                t = time.time()
                results, lost = run_param(d, node, param, gen, args.changes, mode == '1:1', mode)
                s = summarize(results)
                s.update({'mode': mode, 'node_id': node, 'param': param, 'type': ntype, 'lost': lost,
                          'zoom': d.execute_script('return +document.getElementById("viewer").dataset.zoom')})
                report['runs'].append(s)
                log('  %s.%s %s: median %s ms, p95 %s, min %s, max %s (n %d, lost %d); scale %s, region %s; '
                    'compute median %s ms; %.0f s'
                    % (node, param, mode, fmt_ms(s['median']), fmt_ms(s['p95']), fmt_ms(s['min']), fmt_ms(s['max']),
                       s['n'], lost, s['scale'], s['region'], fmt_ms(s['compute_ms']), time.time() - t))
                log('    split (medians): dispatch->POST %s, POST /api/param %s (TTFB %s), POST end->GET start %s, '
                    'GET TTFB %s, GET transfer %s (%d bytes), decode+draw %s, ->frame %s; requests per change %s; '
                    'images painted per change %.2f'
                    % (fmt_ms(s['dispatch_to_post']), fmt_ms(s['post']), fmt_ms(s['post_ttfb']),
                       fmt_ms(s['post_to_get']), fmt_ms(s['get_ttfb']), fmt_ms(s['get_transfer']), s['get_bytes'],
                       fmt_ms(s['decode_draw']), fmt_ms(s['to_frame']),
                       ', '.join('%s %.2f' % kv for kv in s['per_change'].items()), s['images_per_change']))
        errors = [e for e in d.get_log('browser') if e.get('level') == 'SEVERE' and e.get('source') == 'javascript']
        if errors:
            log('JavaScript errors in the page: %r' % errors[:5])
    finally:
        try:
            d.quit()
        except Exception:
            pass
        if server is not None:
            code = server.stop()
            log('inkpass view stopped (exit %s)' % code)
    return report


def print_table(args, report):
    ncpu, model, load = machine()
    cmd = ('/usr/bin/python3 tests/view/latency_bench.py --inkpass %s --source-dir %s --workdir %s --changes %d '
           '--size %s --threads %d --view %s' % (args.inkpass_arg, args.source_dir_arg, args.workdir_arg, args.changes,
                                                 args.size, args.threads, args.view))
    st = report['startup']
    now = datetime.datetime.now().strftime('%Y-%m-%d %H:%M')
    out = []
    out.append('## The viewer in a browser (`inkpass view`, tests/view/latency_bench.py)')
    out.append('')
    out.append('%s, %d CPUs (%s), load %s at the end, INKPASS_THREADS=%d, headless Chromium 1920x1200, '
               '%s render of the still life (spp 1), `samples/graphs/toon.jsonc`, %d changes per row, one run each:'
               % (now, ncpu, model, load, args.threads, args.size, args.changes))
    out.append('')
    out.append('    ' + cmd)
    out.append('')
    out.append('Start: the URL line %.0f ms after the process start; **first image painted %.0f ms after the '
               'process start** (viewing `%s`, scale %s, canvas %dx%d, fitted zoom %.3f; server compute %s ms).'
               % (st['url_ms'], st['first_ms'], query_of(st['first_query']).get('node'), st['first_scale'],
                  st['canvas']['w'], st['canvas']['h'], st['canvas']['zoom'], st['first_compute_ms']))
    out.append('')
    out.append('Change to painted image (`input`+`change` on `#param-NAME` to the first animation frame after the '
               'new image is drawn), ms:')
    out.append('')
    out.append('| parameter (node viewed) | view | request | median | p95 | min | max | server compute (median) | '
               'POST /api/param | POST end → GET | GET /api/image TTFB | transfer | decode + draw | /api/ requests per change |')
    out.append('|---|---|---|---|---|---|---|---|---|---|---|---|---|---|')
    for s in report['runs']:
        req = 'scale %s, %s' % (s['scale'], s['region'])
        counts = ', '.join('%s %.1f' % (k.replace('/api/', ''), v) for k, v in s['per_change'].items())
        out.append('| %s `%s.%s` (%s) | %s | %s | **%s** | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |'
                   % (s['type'], s['node_id'], s['param'], s['node'], 'fit (zoom %.3f)' % s['zoom'] if s['mode'] == 'fit'
                      else '1:1 crop', req, fmt_ms(s['median']), fmt_ms(s['p95']), fmt_ms(s['min']), fmt_ms(s['max']),
                      fmt_ms(s['compute_ms']), fmt_ms(s['post']), fmt_ms(s['post_to_get']), fmt_ms(s['get_ttfb']),
                      fmt_ms(s['get_transfer']), fmt_ms(s['decode_draw']), counts))
    lost = sum(s['lost'] for s in report['runs'])
    if lost:
        out.append('')
        out.append('%d changes painted no image of their own within 120 s and are not in the figures.' % lost)
    print('\n'.join(out), flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--inkpass', required=True)
    ap.add_argument('--source-dir', required=True)
    ap.add_argument('--workdir', required=True)
    ap.add_argument('--changes', type=int, default=50)
    ap.add_argument('--size', default='1920x1080')
    ap.add_argument('--threads', type=int, default=2)
    ap.add_argument('--view', default='out',
                    help='the node the viewer shows while the others are edited (Shift+click selects them), '
                         'or "edited": view the edited node (a click selects and views it); default out')
    args = ap.parse_args()
    if args.changes < 1 or not re.fullmatch(r'\d+x\d+', args.size) or args.threads < 1:
        ap.error('--changes >= 1, --size WxH, --threads >= 1')
    args.inkpass_arg, args.source_dir_arg, args.workdir_arg = args.inkpass, args.source_dir, args.workdir
    args.inkpass = os.path.abspath(args.inkpass)
    args.source_dir = os.path.abspath(args.source_dir)
    args.workdir = os.path.abspath(args.workdir)
    import_selenium('INKPASS_LATENCY_BENCH_REEXEC')
    chromium, chromedriver = find_browser()
    try:
        report = run(args, chromium, chromedriver)
    except Failure as e:
        print('latency_bench: FAIL: %s' % e, flush=True)
        return 1
    except Exception as e:
        import traceback
        traceback.print_exc()
        print('latency_bench: FAIL: %s: %s' % (type(e).__name__, str(e).splitlines()[0] if str(e) else ''), flush=True)
        return 1
    with open(os.path.join(args.workdir, 'latency_report.json'), 'w', encoding='utf-8') as f:
        json.dump(report, f, indent=1)
    print_table(args, report)
    return 0


if __name__ == '__main__':
    sys.exit(main())
