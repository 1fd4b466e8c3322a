// inkpass view: the look-development page. Plain JavaScript, no framework, no build step.
// The API it talks to is docs/viewer-api.md; every request carries the token header.
'use strict';

(function () {
  // ---------------------------------------------------------------- token, api
  function readToken() {
    const q = new URLSearchParams(window.location.search).get('token');
    if (q) return q;
    const meta = document.querySelector('meta[name="inkpass-token"]');
    const t = meta ? meta.getAttribute('content') : '';
    return t && t.indexOf('{{') < 0 ? t : '';
  }
  const TOKEN = readToken();

  const $ = (id) => document.getElementById(id);
  const el = (tag, attrs, ...kids) => {
    const e = document.createElement(tag);
    if (attrs) for (const k of Object.keys(attrs)) {
      const v = attrs[k];
      if (v === undefined || v === null || v === false) continue;
      if (k === 'class') e.className = v;
      else if (k === 'text') e.textContent = v;
      else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
      else if (v === true) e.setAttribute(k, '');
      else e.setAttribute(k, v);
    }
    for (const c of kids) if (c !== null && c !== undefined) e.append(c);
    return e;
  };
  const SVGNS = 'http://www.w3.org/2000/svg';
  const sv = (tag, attrs) => {
    const e = document.createElementNS(SVGNS, tag);
    if (attrs) for (const k of Object.keys(attrs)) if (attrs[k] !== undefined && attrs[k] !== null) e.setAttribute(k, attrs[k]);
    return e;
  };

  let connectionLost = false;
  function setBanner(text, kind) {
    const b = $('banner');
    if (!text) { b.hidden = true; b.textContent = ''; return; }
    b.hidden = false; b.textContent = text; b.className = 'banner' + (kind ? ' ' + kind : '');
  }
  function networkDown(err) {
    if (!connectionLost) {
      connectionLost = true;
      setBanner('Lost the connection to the inkpass server (was `inkpass view` stopped?). ' +
                'Retrying… Edits made now are not applied. (' + (err && err.message ? err.message : err) + ')');
    }
  }
  function networkUp() {
    if (connectionLost) { connectionLost = false; setBanner(''); }
  }

  // fetch with the token; resolves to the Response (any status) or throws on a network error.
  async function apiFetch(method, path, body) {
    const opts = { method, headers: { 'X-Inkpass-Token': TOKEN }, cache: 'no-store' };
    if (body !== undefined) {
      opts.headers['Content-Type'] = 'application/json';
      opts.body = JSON.stringify(body);
    }
    let r;
    try {
      r = await fetch(path, opts);
    } catch (e) {
      networkDown(e);
      throw e;
    }
    networkUp();
    if (r.status === 403) setBanner('The server refused the request (403): this page\'s token is not valid any more. ' +
                                   'Open the URL that `inkpass view` printed.');
    return r;
  }
  async function readJson(r) {
    try { return await r.json(); } catch (e) { return null; }
  }
  function diagsOf(json, fallback) {
    if (json && Array.isArray(json.diagnostics)) return json.diagnostics;
    return [{ severity: 'error', code: 'http', message: fallback }];
  }

  // ---------------------------------------------------------------- state
  let S = null;                 // the server's state (GET /api/state)
  const ui = {
    node: null, port: '', channel: 'rgb', autoRange: true, lo: null, hi: null,
    selected: null, zoom: 1, panX: 0, panY: 0, fitted: false, haveView: false,
  };
  const imageDiags = [];        // run-time diagnostics of the last image request
  const paramDiags = {};        // "node.param" -> diagnostics from a 422

  const nodeById = (id) => (S && S.nodes ? S.nodes.find((n) => n.id === id) : null) || null;
  const isDataChannel = (c) => !['rgb', 'R', 'G', 'B', 'A', 'luminance'].includes(c);

  function portChannels(node, portName) {
    if (!node) return [];
    const outs = node.outputs || [];
    let out = outs.find((o) => o.name === portName);
    if (!out && !portName && outs.length) out = outs[0];
    if (out) return out.channels || [];
    // A sink (no outputs): the channels of what it writes, its first linked input's port.
    for (const inp of node.inputs || []) {
      if (inp.from) {
        const src = nodeById(inp.from.node);
        if (src) return portChannels(src, inp.from.port);
      }
    }
    return [];
  }

  function defaultNode() {
    if (!S || !S.nodes || !S.nodes.length) return null;
    const sink = S.nodes.find((n) => n.kind === 'sink');
    return (sink || S.nodes[S.nodes.length - 1]).id;
  }

  // Takes a new state without touching the DOM (cheap): what an image request needs.
  function adoptState(st) {
    if (!st || typeof st !== 'object') return false;
    const first = S === null;
    S = st;
    S.nodes = S.nodes || [];
    S.diagnostics = S.diagnostics || [];
    S.frames = S.frames || [];
    // A file that does not load (an editor caught half-way through its save, a typo) has no
    // nodes: the viewed and the selected node are kept for when it loads again.
    if (S.nodes.length) {
      if (!ui.node || !nodeById(ui.node)) { ui.node = defaultNode(); ui.port = ''; }
      if (ui.selected && !nodeById(ui.selected)) ui.selected = null;
    }
    if (first && !ui.selected) ui.selected = ui.node;
    fixPortAndChannel();
    return true;
  }
  function renderPanels() {
    panelsDirty = false;
    if (!S) return;
    renderToolbar();
    renderFile();
    renderGraph();
    renderParams();
    renderDiagnostics();
    renderLoadProblems();
  }
  function applyState(st) {
    if (!adoptState(st)) return;
    renderPanels();
    if (!ui.haveView && S.width > 0 && S.height > 0) { fit(); ui.haveView = true; }
    draw();
    scheduleImage(0);
  }
  // After an edit the panels are brought up to date once the image it caused is painted (or at
  // once when no image is on its way), so their DOM work is not on the edit -> image path.
  let panelsDirty = false, panelsTimer = null;
  function renderPanelsSoon() {
    panelsDirty = true;
    if (imgInFlight || imgTimer) return;        // requestImage() flushes them after its paint
    flushPanelsAfterPaint();
  }
  function flushPanelsAfterPaint() {
    if (!panelsDirty || panelsTimer) return;
    panelsTimer = true;
    requestAnimationFrame(() => setTimeout(() => { panelsTimer = null; if (panelsDirty) renderPanels(); }, 0));
  }

  function fixPortAndChannel() {
    const n = nodeById(ui.node);
    if (!n) return;
    const outs = n.outputs || [];
    if (outs.length && !outs.some((o) => o.name === ui.port)) ui.port = outs[0].name;
    if (!outs.length) ui.port = '';
    const chans = portChannels(n, ui.port);
    const hasRGB = chans.some((c) => c === 'R' || c === 'G' || c === 'B');
    if (isDataChannel(ui.channel) && !chans.includes(ui.channel)) ui.channel = hasRGB || !chans.length ? 'rgb' : chans[0];
    else if (!isDataChannel(ui.channel) && chans.length && !hasRGB && !(ui.channel === 'A' && chans.includes('A'))) {
      ui.channel = chans[0];
    }
  }

  async function refreshState() {
    const r = await apiFetch('GET', '/api/state');
    const j = await readJson(r);
    if (r.ok && j) applyState(j);
    else showViewerMessage('Could not read the viewer state', diagsOf(j, 'GET /api/state: HTTP ' + r.status), true);
  }

  // ---------------------------------------------------------------- toolbar
  function setOptions(select, items, value) {
    // items: [{value, label, title}]
    const same = select.options.length === items.length &&
      items.every((it, i) => select.options[i].value === it.value && select.options[i].textContent === it.label);
    if (!same) {
      select.textContent = '';
      for (const it of items) select.append(el('option', { value: it.value, title: it.title || null, text: it.label }));
    }
    select.value = value;
  }

  function renderToolbar() {
    const nodes = S.nodes;
    setOptions($('view-node'), nodes.map((n, i) => ({
      value: n.id, label: (i < 9 ? (i + 1) + ': ' : '') + n.id + ' (' + n.type + ')', title: n.doc })), ui.node || '');
    const n = nodeById(ui.node);
    const outs = n ? n.outputs || [] : [];
    const ports = outs.length ? outs.map((o) => ({ value: o.name, label: o.name + ' [' + (o.channels || []).join(',') + ']', title: o.doc }))
      : [{ value: '', label: n && n.kind === 'sink' ? '(written image)' : '(main)' }];
    setOptions($('port'), ports, ui.port);
    $('port').disabled = ports.length < 2;

    const chans = portChannels(n, ui.port);
    const items = [
      { value: 'rgb', label: 'rgb' }, { value: 'R', label: 'R (red)' }, { value: 'G', label: 'G (green)' },
      { value: 'B', label: 'B (blue)' }, { value: 'A', label: 'A (alpha)' }, { value: 'luminance', label: 'luminance' }];
    for (const c of chans) if (!items.some((it) => it.value === c)) items.push({ value: c, label: c + ' (data)' });
    setOptions($('channel'), items, ui.channel);

    const data = isDataChannel(ui.channel);
    $('range-controls').hidden = !data;
    $('auto-range').checked = ui.autoRange;

    const frames = S.frames;
    const fs = $('frame-slider'), ff = $('frame');
    const idx = Math.max(0, frames.indexOf(S.frame));
    fs.max = String(Math.max(0, frames.length - 1));
    if (!frameDragging) fs.value = String(idx);
    if (document.activeElement !== ff) ff.value = S.frame !== undefined && S.frame !== null ? String(S.frame) : '';
    const single = frames.length <= 1;
    fs.disabled = single; ff.disabled = single;
    $('frame-controls').title = single ? 'Frame ' + S.frame + ' (the graph has only this frame)'
      : 'Frame: ' + frames.length + ' frames, ' + frames[0] + '..' + frames[frames.length - 1];
    if (frames.length) { ff.min = String(Math.min(...frames)); ff.max = String(Math.max(...frames)); }
  }

  $('view-node').addEventListener('change', (e) => viewNode(e.target.value, true));
  $('port').addEventListener('change', (e) => { ui.port = e.target.value; fixPortAndChannel(); renderToolbar(); renderGraph(); scheduleImage(0); });
  $('channel').addEventListener('change', (e) => {
    ui.channel = e.target.value; renderToolbar(); scheduleImage(0);
  });
  $('auto-range').addEventListener('change', (e) => {
    ui.autoRange = e.target.checked;
    if (!ui.autoRange) readRangeFields();
    scheduleImage(0);
  });
  function readRangeFields() {
    const lo = parseFloat($('range-lo').value), hi = parseFloat($('range-hi').value);
    ui.lo = Number.isFinite(lo) ? lo : null; ui.hi = Number.isFinite(hi) ? hi : null;
  }
  for (const id of ['range-lo', 'range-hi']) {
    $(id).addEventListener('change', () => {
      ui.autoRange = false; $('auto-range').checked = false; readRangeFields(); scheduleImage(0);
    });
  }

  function viewNode(id, select) {
    if (!nodeById(id)) return;
    if (ui.node !== id) { ui.node = id; ui.port = ''; }
    if (select) ui.selected = id;
    fixPortAndChannel();
    renderToolbar();
    renderGraph();
    renderParams();
    scheduleImage(0);
  }
  // Selects a node for editing; with view (the default, a plain click) it is viewed too,
  // without (Shift/Ctrl+click) the viewer keeps showing what it shows.
  function selectNode(id, opts) {
    if (!nodeById(id)) return false;
    if (!opts || opts.view !== false) { viewNode(id, true); return true; }
    ui.selected = id;
    renderGraph();
    renderParams();
    return true;
  }
  window.inkpassSelect = selectNode;

  // frame: slider over the index in state.frames, number field with the frame number
  let frameDragging = false;
  let frameInFlight = false, framePending = null;
  async function sendFrame(frame) {
    if (frameInFlight) { framePending = frame; return; }
    frameInFlight = true;
    try {
      const r = await apiFetch('POST', '/api/frame', { frame });
      const j = await readJson(r);
      if (r.ok && j) applyState(j);
      else showViewerMessage('Could not change the frame', diagsOf(j, 'POST /api/frame: HTTP ' + r.status));
    } catch (e) { /* banner shown */ }
    frameInFlight = false;
    if (framePending !== null) { const f = framePending; framePending = null; sendFrame(f); }
  }
  $('frame-slider').addEventListener('pointerdown', () => { frameDragging = true; });
  window.addEventListener('pointerup', () => { frameDragging = false; });
  $('frame-slider').addEventListener('input', (e) => {
    const f = S.frames[parseInt(e.target.value, 10)];
    if (f === undefined) return;
    $('frame').value = String(f);
    sendFrame(f);
  });
  $('frame').addEventListener('change', (e) => {
    const f = parseInt(e.target.value, 10);
    if (!Number.isFinite(f)) return;
    let best = S.frames[0];
    for (const x of S.frames) if (Math.abs(x - f) < Math.abs(best - f)) best = x;
    if (best === undefined) return;
    e.target.value = String(best);
    sendFrame(best);
  });

  // ---------------------------------------------------------------- file, save, command
  function renderFile() {
    const f = S.file || '';
    $('file-name').textContent = f.split('/').pop() || '(no file)';
    $('file-name').title = f + (S.display ? '\nviewed through OCIO ' + S.display + ' / ' + (S.view || '') : '');
    $('dirty-mark').hidden = !S.dirty;
    $('save').disabled = !S.dirty || saving;
    const ct = $('command-text');
    if (ct.value !== (S.command || '')) ct.value = S.command || '';
  }

  let saving = false;
  $('save').addEventListener('click', async () => {
    if (saving) return;
    saving = true; $('save').disabled = true;
    const res = $('save-result');
    res.className = 'save-result'; res.textContent = 'Saving…';
    try {
      const r = await apiFetch('POST', '/api/save');
      const j = await readJson(r);
      if (r.ok && j) {
        const changed = Array.isArray(j.changed) && j.changed.length ? ': ' + j.changed.join(', ') : ' (nothing changed)';
        res.className = 'save-result ok';
        res.textContent = 'Saved ' + (j.saved || '') + changed;
      } else {
        res.className = 'save-result error';
        res.textContent = 'Not saved: ' + diagsOf(j, 'HTTP ' + r.status).map(diagText).join('\n');
      }
    } catch (e) {
      res.className = 'save-result error'; res.textContent = 'Not saved: the server is not reachable.';
    }
    saving = false;
    try { await refreshState(); } catch (e) { /* banner */ }
    if (S) renderFile();
  });

  $('copy-command').addEventListener('click', async () => {
    const text = S ? S.command || '' : '';
    const res = $('save-result');
    const ct = $('command-text');
    ct.value = text;
    try {
      if (!navigator.clipboard || !window.isSecureContext) throw new Error('no clipboard API');
      await navigator.clipboard.writeText(text);
      res.className = 'save-result ok'; res.textContent = 'Command copied to the clipboard.';
    } catch (e) {
      ct.focus(); ct.select();
      let ok = false;
      try { ok = document.execCommand('copy'); } catch (e2) { ok = false; }
      res.className = 'save-result' + (ok ? ' ok' : '');
      res.textContent = ok ? 'Command copied to the clipboard.' : 'The browser refused the clipboard: the command is selected below, press Ctrl+C.';
    }
  });
  $('command-text').addEventListener('focus', (e) => e.target.select());

  // ---------------------------------------------------------------- diagnostics
  function diagWhere(d) {
    const parts = [];
    if (d.node) parts.push(d.node + (d.param ? '.' + d.param : ''));
    if (d.line) parts.push('line ' + d.line + (d.column ? ':' + d.column : ''));
    return parts.join(', ');
  }
  function diagText(d) {
    return (d.severity || 'error') + (d.code ? '[' + d.code + ']' : '') + ': ' + (d.message || '') +
      (d.hint ? ' (' + d.hint + ')' : '');
  }
  function diagElement(d, tag) {
    const e = el(tag || 'div', { class: 'diag ' + (d.severity || 'error') },
      el('span', { class: 'sev', text: (d.severity || 'error') + (d.code ? '[' + d.code + ']' : '') }), ' ',
      diagWhere(d) ? el('span', { class: 'where', text: diagWhere(d) + ': ' }) : null,
      el('span', { class: 'msg', text: d.message || '' }),
      d.hint ? el('div', { class: 'hint', text: 'hint: ' + d.hint }) : null);
    return e;
  }
  function allDiagnostics() {
    const out = (S ? S.diagnostics : []).slice();
    for (const k of Object.keys(paramDiags)) for (const d of paramDiags[k]) out.push(d);
    for (const d of imageDiags) out.push(d);
    return out;
  }
  function renderDiagnostics() {
    const list = $('diagnostics');
    list.textContent = '';
    const all = allDiagnostics();
    const errors = all.filter((d) => (d.severity || 'error') === 'error').length;
    $('diag-count').textContent = all.length ? '(' + errors + ' errors, ' + (all.length - errors) + ' other)' : '(none)';
    $('diag-count').className = 'count' + (errors ? '' : ' zero');
    if (!all.length) { list.append(el('li', { class: 'none', text: 'No problems.' })); return; }
    for (const d of all) {
      const li = diagElement(d, 'li');
      if (d.node && nodeById(d.node)) {
        li.classList.add('clickable');
        li.title = 'Click to select ' + d.node;
        li.addEventListener('click', () => { ui.selected = d.node; renderGraph(); renderParams(); });
      }
      list.append(li);
    }
  }

  function showViewerMessage(title, diags, big) {
    const m = $('viewer-message');
    if (!title) { m.hidden = true; m.textContent = ''; return; }
    m.hidden = false;
    m.className = 'viewer-message' + (big ? ' big' : '');
    m.textContent = '';
    m.append(el('h2', { text: title }));
    for (const d of diags || []) m.append(diagElement(d));
  }
  function renderLoadProblems() {
    const failed = !S.nodes.length || !(S.width > 0 && S.height > 0);
    if (failed) {
      const errs = S.diagnostics.length ? S.diagnostics : [{ severity: 'error', code: 'empty', message: 'The graph has no nodes.' }];
      showViewerMessage('The graph ' + (S.file || '') + ' did not load. Fix the file: the viewer reloads it when it changes.', errs, true);
    } else if (imageDiags.length) {
      showViewerMessage('The image of ' + ui.node + ' could not be computed', imageDiags);
    } else showViewerMessage(null);
  }

  // ---------------------------------------------------------------- viewer canvas
  const canvas = $('viewer');
  const ctx = canvas.getContext('2d', { alpha: false });
  let shown = null;   // { bitmap, region:[x,y,w,h], scale, key, engineProxy }
  let dpr = window.devicePixelRatio || 1;

  function resizeCanvas() {
    dpr = window.devicePixelRatio || 1;
    const r = canvas.getBoundingClientRect();
    const w = Math.max(1, Math.round(r.width * dpr)), h = Math.max(1, Math.round(r.height * dpr));
    if (canvas.width !== w || canvas.height !== h) {
      const cx = canvas.width / 2, cy = canvas.height / 2;
      canvas.width = w; canvas.height = h;
      if (ui.fitted) fit();
      else { ui.panX += w / 2 - cx; ui.panY += h / 2 - cy; ui.panX = Math.round(ui.panX); ui.panY = Math.round(ui.panY); }
      draw();
      scheduleImage();
    }
  }
  new ResizeObserver(resizeCanvas).observe($('viewer-wrap'));

  function imgW() { return S ? S.width || 0 : 0; }
  function imgH() { return S ? S.height || 0 : 0; }

  function fit() {
    const W = imgW(), H = imgH();
    if (!(W > 0 && H > 0)) return;
    const z = Math.min(canvas.width / W, canvas.height / H) * 0.96;
    ui.zoom = z > 0 ? z : 1;
    ui.panX = Math.round((canvas.width - W * ui.zoom) / 2);
    ui.panY = Math.round((canvas.height - H * ui.zoom) / 2);
    ui.fitted = true;
  }
  function oneToOne() {
    // keep the image point at the centre of the viewer where it is
    const cx = canvas.width / 2, cy = canvas.height / 2;
    const ix = (cx - ui.panX) / ui.zoom, iy = (cy - ui.panY) / ui.zoom;
    ui.zoom = 1;
    ui.panX = Math.round(cx - ix); ui.panY = Math.round(cy - iy);
    // when the whole image fits, centre it exactly
    if (imgW() <= canvas.width && imgH() <= canvas.height) {
      ui.panX = Math.round((canvas.width - imgW()) / 2); ui.panY = Math.round((canvas.height - imgH()) / 2);
    }
    ui.fitted = false;
  }
  function zoomAbout(sx, sy, factor) {
    let z = ui.zoom * factor;
    z = Math.min(64, Math.max(1 / 64, z));
    // snap to 1:1 when passing near it, so pixels stay crisp
    if (Math.abs(z - 1) < 0.04) z = 1;
    const k = z / ui.zoom;
    ui.panX = sx - (sx - ui.panX) * k;
    ui.panY = sy - (sy - ui.panY) * k;
    if (z === 1) { ui.panX = Math.round(ui.panX); ui.panY = Math.round(ui.panY); }
    ui.zoom = z;
    ui.fitted = false;
  }
  $('fit').addEventListener('click', () => { fit(); draw(); scheduleImage(); });
  $('one-to-one').addEventListener('click', () => { oneToOne(); draw(); scheduleImage(); });

  function draw() {
    const w = canvas.width, h = canvas.height;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.fillStyle = '#111113';
    ctx.fillRect(0, 0, w, h);
    const W = imgW(), H = imgH();
    if (!(W > 0 && H > 0)) { updateViewInfo(); return; }
    const x0 = ui.panX, y0 = ui.panY, dw = W * ui.zoom, dh = H * ui.zoom;
    ctx.fillStyle = '#000';
    ctx.fillRect(x0, y0, dw, dh);
    if (shown) {
      const [rx, ry, rw, rh] = shown.region;
      ctx.imageSmoothingEnabled = ui.zoom < 1 && shown.scale === 1 ? true : ui.zoom * shown.scale < 1;
      ctx.globalAlpha = imageDiags.length ? 0.35 : 1;   // an older image under an error: dimmed
      // unassociated RGBA over the black image area: transparent parts show colour x alpha
      ctx.drawImage(shown.bitmap, 0, 0, shown.bitmap.width, shown.bitmap.height,
        x0 + rx * ui.zoom, y0 + ry * ui.zoom, rw * ui.zoom, rh * ui.zoom);
    }
    ctx.globalAlpha = 1;
    ctx.strokeStyle = '#555';
    ctx.lineWidth = 1;
    ctx.strokeRect(x0 - 0.5, y0 - 0.5, dw + 1, dh + 1);
    updateViewInfo();
  }
  function updateViewInfo() {
    // the view transform, for tests and tools: canvas pixel = pan + image pixel * zoom
    canvas.dataset.zoom = String(ui.zoom);
    canvas.dataset.panX = String(ui.panX);
    canvas.dataset.panY = String(ui.panY);
    const W = imgW(), H = imgH();
    const sc = shown ? shown.scale : 1;
    $('view-info').textContent = W > 0 ? W + '×' + H + '  zoom ' + (ui.zoom * 100).toFixed(ui.zoom < 0.1 ? 1 : 0) + '%' +
      (sc > 1 ? '  proxy ' + (100 / sc).toFixed(0) + '%' : '') +
      (shown && shown.engineProxy > 1 ? ', computed at 1/' + shown.engineProxy : '') : '';
  }

  // ---------------------------------------------------------------- image requests
  // zoomed out, the server sends the image at the size shown (a proxy: each pixel the area
  // average of its footprint); 1/zoom is rounded to 1/64 so that tiny zoom changes keep it.
  // Up to 10% above a scale the engine computes at (the state's proxy_scales) it asks for
  // that one: the server then sends the engine's pixels as they are, and the canvas shrinks
  // them the last few percent.
  const MAX_SCALE = 8;
  function wantedScale() {
    if (!(ui.zoom < 1)) return 1;
    const scale = Math.min(MAX_SCALE, Math.max(1, Math.round(64 / ui.zoom) / 64));
    for (const s of (S && S.proxy_scales) || []) if (s > 1 && scale >= s && scale <= s * 1.1) return s;
    return scale;
  }
  function visibleRegion(scale) {
    const W = imgW(), H = imgH();
    let x0 = Math.floor(-ui.panX / ui.zoom), y0 = Math.floor(-ui.panY / ui.zoom);
    let x1 = Math.ceil((canvas.width - ui.panX) / ui.zoom), y1 = Math.ceil((canvas.height - ui.panY) / ui.zoom);
    x0 = Math.max(0, x0); y0 = Math.max(0, y0); x1 = Math.min(W, x1); y1 = Math.min(H, y1);
    if (x1 <= x0 || y1 <= y0) return null;
    // align to the proxy's footprints so the pixels do not shimmer while panning
    x0 = Math.floor(Math.floor(x0 / scale) * scale); y0 = Math.floor(Math.floor(y0 / scale) * scale);
    x1 = Math.min(W, Math.ceil(Math.ceil(x1 / scale) * scale)); y1 = Math.min(H, Math.ceil(Math.ceil(y1 / scale) * scale));
    return [x0, y0, x1 - x0, y1 - y0];
  }
  function imageQuery() {
    if (!S || !ui.node || !(imgW() > 0 && imgH() > 0)) return null;
    const scale = wantedScale();
    const reg = visibleRegion(scale);
    if (!reg) return null;
    const p = new URLSearchParams();
    p.set('node', ui.node); p.set('port', ui.port || ''); p.set('frame', String(S.frame));
    p.set('channel', ui.channel);
    p.set('x', reg[0]); p.set('y', reg[1]); p.set('w', reg[2]); p.set('h', reg[3]); p.set('scale', scale);
    if (isDataChannel(ui.channel) && !ui.autoRange && ui.lo !== null && ui.hi !== null) {
      p.set('lo', String(ui.lo)); p.set('hi', String(ui.hi));
    }
    return { query: p.toString(), region: reg, scale };
  }

  let imgTimer = null, imgInFlight = false, imgPending = false, imageCounter = 0;
  let lastRequestedKey = null;
  function scheduleImage(delay) {
    if (imgTimer) clearTimeout(imgTimer);
    imgTimer = setTimeout(() => { imgTimer = null; requestImage(); }, delay === undefined ? 50 : delay);
  }
  async function requestImage() {
    if (imgInFlight) { imgPending = true; return; }
    const q = imageQuery();
    if (!q) return;
    const key = q.query + '#' + S.version;
    if (key === lastRequestedKey) return;   // this exact image (same graph version) is shown or failed already
    imgInFlight = true; imgPending = false;
    lastRequestedKey = key;
    const loading = setTimeout(() => { $('viewer-loading').hidden = false; }, 250);
    const t0 = performance.now();
    try {
      const r = await apiFetch('GET', '/api/image?' + q.query);
      if (r.ok) {
        const buf = await r.arrayBuffer();
        const rtt = performance.now() - t0;
        const w = parseInt(r.headers.get('X-Image-Width'), 10), h = parseInt(r.headers.get('X-Image-Height'), 10);
        if (!(w > 0 && h > 0) || buf.byteLength !== w * h * 4) throw new Error('bad image: ' + w + 'x' + h + ', ' + buf.byteLength + ' bytes');
        let region = q.region;
        const xr = (r.headers.get('X-Region') || '').split(',').map(Number);
        if (xr.length === 4 && xr.every(Number.isFinite)) region = xr;
        // The bytes as sent (unassociated alpha, like a PNG), no copy, no per-pixel loop;
        // the bitmap is decoded off the main thread and drawn over black (as Nuke shows alpha).
        const bitmap = await createImageBitmap(new ImageData(new Uint8ClampedArray(buf), w, h),
          { premultiplyAlpha: 'default', colorSpaceConversion: 'none' });
        if (shown && shown.bitmap) shown.bitmap.close();
        const engineProxy = parseFloat(r.headers.get('X-Proxy') || '1');
        shown = { bitmap, region, scale: q.scale, key, engineProxy: engineProxy > 1 ? engineProxy : 1 };
        const range = r.headers.get('X-Range');
        if (range && ui.autoRange) {
          const [lo, hi] = range.split(',').map(Number);
          if (Number.isFinite(lo)) $('range-lo').value = String(+lo.toPrecision(6));
          if (Number.isFinite(hi)) $('range-hi').value = String(+hi.toPrecision(6));
        }
        const cms = r.headers.get('X-Compute-Ms');
        $('compute-ms').textContent = cms !== null ? (+parseFloat(cms).toFixed(1)).toString() : '–';
        $('roundtrip-ms').textContent = rtt.toFixed(0);
        const hadDiags = imageDiags.length > 0;
        imageDiags.length = 0;
        if (hadDiags) { renderDiagnostics(); renderLoadProblems(); renderGraph(); }
        draw();
        imageCounter += 1;
        document.body.dataset.imageParams = q.query;
        document.body.dataset.imageVersion = String(imageCounter);
        scheduleStatsRefresh();
        flushPanelsAfterPaint();
      } else {
        const j = await readJson(r);
        imageDiags.length = 0;
        for (const d of diagsOf(j, 'GET /api/image: HTTP ' + r.status)) imageDiags.push(d);
        $('roundtrip-ms').textContent = (performance.now() - t0).toFixed(0);
        renderDiagnostics(); renderLoadProblems(); renderGraph(); draw();
      }
    } catch (e) {
      lastRequestedKey = null;  // try again on the next change
      if (!connectionLost) {
        imageDiags.length = 0;
        imageDiags.push({ severity: 'error', code: 'image', message: String(e && e.message ? e.message : e) });
        renderDiagnostics(); renderLoadProblems();
      }
    }
    clearTimeout(loading);
    $('viewer-loading').hidden = true;
    imgInFlight = false;
    if (imgPending) { imgPending = false; requestImage(); }
    if (!imgInFlight) flushPanelsAfterPaint();
  }

  // The nodes' run times and cache states change when an image is computed, without a new
  // version: read the state again shortly after an image (not for every image while panning).
  // Only the stats of the nodes are taken from it (the graph's text and dots, in place); a new
  // version is left to the version poll.
  let statsTimer = null, statsGen = 0;
  const whenIdle = window.requestIdleCallback ? (f) => window.requestIdleCallback(f, { timeout: 500 }) : (f) => setTimeout(f, 0);
  function scheduleStatsRefresh() {
    if (statsTimer) clearTimeout(statsTimer);
    const gen = ++statsGen;
    statsTimer = setTimeout(() => { statsTimer = null; whenIdle(() => { if (gen === statsGen) refreshStats(); }); }, 250);
  }
  async function refreshStats() {
    {
      if (imgInFlight || paramInFlight || paramQueue.size) return;
      try {
        const r = await apiFetch('GET', '/api/state');
        const j = await readJson(r);
        if (!(r.ok && j && S && j.version === S.version && Array.isArray(j.nodes))) return;
        for (const jn of j.nodes) {
          const n = nodeById(jn.id);
          if (n) n.stats = jn.stats;
        }
        updateGraphStats();
      } catch (e) { /* banner */ }
    }
  }

  // ---------------------------------------------------------------- viewer mouse: pan, zoom, probe
  function canvasPoint(ev) {
    const r = canvas.getBoundingClientRect();
    return [(ev.clientX - r.left) * dpr, (ev.clientY - r.top) * dpr];
  }
  let pan = null;
  canvas.addEventListener('pointerdown', (ev) => {
    if (ev.button !== 0 && ev.button !== 1) return;
    ev.preventDefault();
    canvas.focus();
    const [sx, sy] = canvasPoint(ev);
    pan = { sx, sy, px: ui.panX, py: ui.panY, id: ev.pointerId };
    canvas.setPointerCapture(ev.pointerId);
    canvas.classList.add('panning');
  });
  canvas.addEventListener('pointermove', (ev) => {
    const [sx, sy] = canvasPoint(ev);
    if (pan) {
      ui.panX = Math.round(pan.px + sx - pan.sx); ui.panY = Math.round(pan.py + sy - pan.sy);
      ui.fitted = false;
      draw();
      scheduleImage();
    }
    probeAt(sx, sy);
  });
  function endPan(ev) {
    if (!pan) return;
    try { canvas.releasePointerCapture(pan.id); } catch (e) { /* gone */ }
    pan = null; canvas.classList.remove('panning');
    scheduleImage();
  }
  canvas.addEventListener('pointerup', endPan);
  canvas.addEventListener('pointercancel', endPan);
  canvas.addEventListener('auxclick', (ev) => ev.preventDefault());
  canvas.addEventListener('mousedown', (ev) => { if (ev.button === 1) ev.preventDefault(); });  // no autoscroll on middle drag
  canvas.addEventListener('wheel', (ev) => {
    ev.preventDefault();
    const [sx, sy] = canvasPoint(ev);
    let dy = ev.deltaY;
    if (ev.deltaMode === 1) dy *= 16; else if (ev.deltaMode === 2) dy *= 400;
    zoomAbout(sx, sy, Math.pow(2, -dy / 300));
    draw();
    scheduleImage();
    probeAt(sx, sy);
  }, { passive: false });
  canvas.addEventListener('pointerleave', () => {
    probeWanted = null;
    $('probe').textContent = 'Move the cursor over the image to read its pixels.';
  });

  let probeInFlight = false, probeWanted = null, lastProbeKey = null;
  function probeAt(sx, sy) {
    const W = imgW(), H = imgH();
    const x = Math.floor((sx - ui.panX) / ui.zoom), y = Math.floor((sy - ui.panY) / ui.zoom);
    if (!(W > 0) || x < 0 || y < 0 || x >= W || y >= H) {
      probeWanted = null;
      $('probe').textContent = 'x ' + x + '  y ' + y + '  (outside the image, ' + W + '×' + H + ')';
      return;
    }
    probeWanted = { x, y };
    sendProbe();
  }
  async function sendProbe() {
    if (probeInFlight || !probeWanted || !S) return;
    const { x, y } = probeWanted;
    const p = new URLSearchParams({ node: ui.node || '', port: ui.port || '', frame: String(S.frame), x: String(x), y: String(y) });
    const key = p.toString() + '#' + S.version;
    if (key === lastProbeKey) return;
    probeInFlight = true; lastProbeKey = key;
    try {
      const r = await apiFetch('GET', '/api/probe?' + p.toString());
      const j = await readJson(r);
      if (r.ok && j) showProbe(j);
      else $('probe').textContent = 'x ' + x + '  y ' + y + '  ' + diagsOf(j, 'HTTP ' + r.status).map((d) => d.message).join('; ');
    } catch (e) {
      lastProbeKey = null;
    }
    probeInFlight = false;
    if (probeWanted && (probeWanted.x !== x || probeWanted.y !== y)) setTimeout(sendProbe, 30);
  }
  function fmt(v) {
    if (typeof v !== 'number') return String(v);
    if (!Number.isFinite(v)) return String(v);
    const a = Math.abs(v);
    if (a !== 0 && (a >= 1e5 || a < 1e-3)) return v.toExponential(3);
    return v.toFixed(4);
  }
  function showProbe(j) {
    const pr = $('probe');
    pr.textContent = '';
    pr.append('x ' + j.x + '  y ' + j.y);
    const ch = j.channels || {};
    for (const k of Object.keys(ch)) pr.append('  ', el('span', { class: 'ch', text: k + ' ' + fmt(ch[k]) }));
    if (Array.isArray(j.display)) {
      const d = j.display;
      pr.append(el('span', { class: 'swatch', style: 'background: rgb(' + (d[0] | 0) + ',' + (d[1] | 0) + ',' + (d[2] | 0) + ')' }));
      pr.append('  ', el('span', { class: 'ch', text: 'display ' + d.join(' ') + (S.display ? ' (' + S.display + ')' : '') }));
    }
  }

  // ---------------------------------------------------------------- keyboard
  document.addEventListener('keydown', (ev) => {
    const t = ev.target;
    if (t && (t.tagName === 'INPUT' || t.tagName === 'TEXTAREA' || t.tagName === 'SELECT' || t.isContentEditable)) return;
    if (ev.ctrlKey || ev.metaKey || ev.altKey) return;
    if (ev.key === 'f' || ev.key === 'F') { fit(); draw(); scheduleImage(); ev.preventDefault(); }
    else if (ev.key === 'h' || ev.key === 'H') { oneToOne(); draw(); scheduleImage(); ev.preventDefault(); }
    else if (/^[1-9]$/.test(ev.key) && S) {
      const n = S.nodes[parseInt(ev.key, 10) - 1];
      if (n) { viewNode(n.id, true); ev.preventDefault(); }
    }
  });

  // ---------------------------------------------------------------- splitter
  (function () {
    const sp = $('splitter');
    let drag = null;
    sp.addEventListener('pointerdown', (ev) => {
      drag = { y: ev.clientY, h: $('graph-panel').getBoundingClientRect().height };
      sp.setPointerCapture(ev.pointerId); ev.preventDefault();
    });
    sp.addEventListener('pointermove', (ev) => {
      if (!drag) return;
      const h = Math.max(60, Math.min(window.innerHeight - 200, drag.h - (ev.clientY - drag.y)));
      document.documentElement.style.setProperty('--graph-h', h + 'px');
    });
    const end = () => { if (drag) { drag = null; renderGraph(); } };
    sp.addEventListener('pointerup', end);
    sp.addEventListener('pointercancel', end);
  })();

  // ---------------------------------------------------------------- node graph (SVG)
  const svg = $('graph');
  const NODE_W = 150;
  const nodeHeight = (n) => Math.max(54, 16 * Math.max((n.inputs || []).length, (n.outputs || []).length) + 12);
  let dragNode = null;      // { id, start:[x,y], orig:[x,y], moved }
  const localPos = {};      // positions moved here, until the server's state has them
  let frozenViewBox = null;
  let graphStale = false;

  function layout() {
    const pos = {};
    const nodes = S.nodes;
    const depth = {};
    const visiting = {};
    const depthOf = (n) => {
      if (depth[n.id] !== undefined) return depth[n.id];
      if (visiting[n.id]) return 0;   // a cycle: the diagnostics say so
      visiting[n.id] = true;
      let d = 0;
      for (const inp of n.inputs || []) {
        const src = inp.from ? nodeById(inp.from.node) : null;
        if (src) d = Math.max(d, depthOf(src) + 1);
      }
      visiting[n.id] = false;
      depth[n.id] = d;
      return d;
    };
    const rows = {};
    for (const n of nodes) {
      const d = depthOf(n);
      const row = rows[d] || 0;
      rows[d] = row + 1;
      pos[n.id] = [20 + d * (NODE_W + 60), 20 + row * 84];
    }
    for (const n of nodes) {
      if (localPos[n.id]) pos[n.id] = localPos[n.id];
      else if (Array.isArray(n.position) && n.position.length === 2) pos[n.id] = [+n.position[0], +n.position[1]];
    }
    return pos;
  }

  function nodeDiagSeverity(id) {
    let sev = null;
    for (const d of allDiagnostics()) {
      if (d.node !== id) continue;
      if ((d.severity || 'error') === 'error') return 'error';
      sev = 'warning';
    }
    return sev;
  }

  function renderGraph() {
    // not while a pointer is down on a node: replacing its group would lose the click or drag
    if (!S) return;
    if (dragNode) { graphStale = true; return; }
    graphStale = false;
    svg.textContent = '';
    if (!S.nodes.length) {
      const t = sv('text', { x: 20, y: 30, class: 'empty' });
      t.textContent = 'No nodes: the graph did not load (see the diagnostics).';
      svg.append(t);
      svg.removeAttribute('viewBox');
      return;
    }
    const pos = layout();
    const links = sv('g', { class: 'links' });
    const nodesG = sv('g', { class: 'nodes' });
    svg.append(links, nodesG);
    const portY = (n, i, count) => 12 + (nodeHeight(n) - 12) * (i + 1) / (count + 1);
    const outPos = (n, portName) => {
      const outs = n.outputs || [];
      let i = outs.findIndex((o) => o.name === portName);
      if (i < 0) i = 0;
      const p = pos[n.id];
      return [p[0] + NODE_W, p[1] + portY(n, i, Math.max(1, outs.length))];
    };
    let minX = Infinity, minY = Infinity, maxX = -Infinity, maxY = -Infinity;
    for (const n of S.nodes) {
      const [x, y] = pos[n.id];
      const h = nodeHeight(n);
      minX = Math.min(minX, x); minY = Math.min(minY, y); maxX = Math.max(maxX, x + NODE_W); maxY = Math.max(maxY, y + h);
      // links into this node
      const ins = n.inputs || [];
      ins.forEach((inp, i) => {
        if (!inp.from) return;
        const src = nodeById(inp.from.node);
        if (!src) return;
        const [x1, y1] = outPos(src, inp.from.port);
        const x2 = x, y2 = y + portY(n, i, ins.length);
        const dx = Math.max(30, Math.abs(x2 - x1) / 2);
        const d = 'M' + x1 + ',' + y1 + ' C' + (x1 + dx) + ',' + y1 + ' ' + (x2 - dx) + ',' + y2 + ' ' + x2 + ',' + y2;
        const label = inp.from.node + '.' + (inp.from.port || '') + ' → ' + n.id + '.' + inp.name;
        const hit = sv('path', { d, class: 'link-hit' });
        const tt = sv('title'); tt.textContent = label; hit.append(tt);
        const path = sv('path', { d, class: 'link' + (src.id === ui.node && (inp.from.port || '') === (ui.port || '') ? ' viewed' : ''),
          id: 'link-' + n.id + '-' + inp.name });
        const tt2 = sv('title'); tt2.textContent = label; path.append(tt2);
        links.append(hit, path);
      });
    }
    for (const n of S.nodes) nodesG.append(nodeGroup(n, pos[n.id], portY));
    // view box: the whole graph, never magnified above 1
    const r = svg.getBoundingClientRect();
    const pad = 20;
    const bw = maxX - minX + 2 * pad, bh = maxY - minY + 2 * pad;
    const s = Math.min(1, (r.width || bw) / bw, (r.height || bh) / bh);
    const vw = (r.width || bw) / s, vh = (r.height || bh) / s;
    const vb = frozenViewBox || [minX - pad, minY - pad, vw, vh];
    svg.setAttribute('viewBox', vb.join(' '));
  }

  function nodeTitle(n) {
    const idx = S.nodes.indexOf(n);
    const st = n.stats || {};
    return n.id + ' (' + n.type + ', ' + (n.kind || '') + (n.category ? ', ' + n.category : '') + ')' +
      (idx < 9 ? '  key ' + (idx + 1) : '') + '\n' + (n.doc || '') +
      '\n' + (st.state || 'idle') + (st.ms !== undefined && st.ms !== null ? ', ' + st.ms + ' ms' : '') +
      allDiagnostics().filter((d) => d.node === n.id).map((d) => '\n' + diagText(d)).join('') +
      '\nclick: view and edit · Shift/Ctrl+click: edit, keep the view';
  }
  function statsText(n) {
    const st = n.stats || {};
    const stateName = st.state || 'idle';
    const msText = st.ms !== undefined && st.ms !== null && stateName !== 'idle' ? (+st.ms).toFixed(st.ms < 10 ? 1 : 0) + ' ms' : '';
    return [stateName, stateName + (msText ? ' · ' + msText : '')];
  }
  // the node stats only, in the existing SVG (no rebuild)
  function updateGraphStats() {
    if (!S) return;
    if (dragNode) { graphStale = true; return; }
    for (const n of S.nodes) {
      const g = document.getElementById('node-' + n.id);
      if (!g) continue;
      const [stateName, text] = statsText(n);
      const t3 = g.querySelector(':scope > text.ms');
      if (t3 && t3.textContent !== text) t3.textContent = text;
      const dot = g.querySelector(':scope > circle.state');
      if (dot) dot.setAttribute('class', 'state state-' + stateName);
      const title = g.querySelector(':scope > title');
      if (title) title.textContent = nodeTitle(n);
    }
  }

  function nodeGroup(n, p, portY) {
    const h = nodeHeight(n);
    const sev = nodeDiagSeverity(n.id);
    const classes = ['node', 'kind-' + (n.kind || 'pixel')];
    if (n.id === ui.selected) classes.push('selected');
    if (n.id === ui.node) classes.push('viewed');
    if (sev) classes.push(sev);
    const g = sv('g', { id: 'node-' + n.id, class: classes.join(' '), transform: 'translate(' + p[0] + ',' + p[1] + ')',
      'data-node': n.id });
    const idx = S.nodes.indexOf(n);
    const title = sv('title');
    title.textContent = nodeTitle(n);
    g.append(title);
    g.append(sv('rect', { class: 'box', x: 0, y: 0, width: NODE_W, height: h, rx: 5 }));
    if (n.id === ui.node) g.append(sv('rect', { class: 'badge', x: 0, y: 0, width: 5, height: h, rx: 2 }));
    const t1 = sv('text', { x: 10, y: 17, class: 'id' }); t1.textContent = n.id; t1.setAttribute('font-weight', 'bold');
    const t2 = sv('text', { x: 10, y: 31, class: 'type' }); t2.textContent = n.type + (idx < 9 ? '  [' + (idx + 1) + ']' : '');
    const [stateName, stText] = statsText(n);
    const t3 = sv('text', { x: 22, y: 46, class: 'ms' }); t3.textContent = stText;
    const dot = sv('circle', { cx: 14, cy: 42.5, r: 4, class: 'state state-' + stateName });
    g.append(t1, t2, dot, t3);
    if (sev) {
      const te = sv('text', { x: NODE_W - 10, y: 17, class: 'err', 'text-anchor': 'end' });
      te.textContent = sev === 'error' ? '⚠ error' : '⚠';
      if (sev !== 'error') te.setAttribute('style', 'fill: var(--warning)');
      g.append(te);
    }
    const ins = n.inputs || [], outs = n.outputs || [];
    ins.forEach((inp, i) => {
      const y = portY(n, i, ins.length);
      const c = sv('circle', { cx: 0, cy: y, r: 4.5, class: 'port in' + (inp.optional ? ' optional' : '') });
      const tt = sv('title');
      tt.textContent = 'input ' + inp.name + (inp.optional ? ' (optional)' : '') + (inp.from ? ' ← ' + inp.from.node + '.' + (inp.from.port || '') : ' (not linked)') +
        (inp.doc ? '\n' + inp.doc : '');
      c.append(tt);
      const lab = sv('text', { x: 7, y: y + 3, class: 'port-label' }); lab.textContent = inp.name;
      g.append(c);
      if (ins.length > 1) g.append(lab);
    });
    outs.forEach((o, i) => {
      const y = portY(n, i, outs.length);
      const c = sv('circle', { cx: NODE_W, cy: y, r: 4.5, class: 'port out' });
      const tt = sv('title');
      tt.textContent = 'output ' + o.name + ' [' + (o.channels || []).join(',') + ']' + (o.doc ? '\n' + o.doc : '') + '\nclick: view this port';
      c.append(tt);
      c.addEventListener('click', (ev) => { ev.stopPropagation(); ui.port = o.name; viewNode(n.id, true); ui.port = o.name; fixPortAndChannel(); renderToolbar(); renderGraph(); scheduleImage(0); });
      const lab = sv('text', { x: NODE_W - 7, y: y + 3, class: 'port-label', 'text-anchor': 'end' }); lab.textContent = o.name;
      g.append(c);
      if (outs.length > 1) g.append(lab);
    });
    g.addEventListener('pointerdown', (ev) => {
      if (ev.button !== 0) return;
      const pt = svgPoint(ev);
      dragNode = { id: n.id, start: pt, orig: p.slice(), moved: false, g, pointerId: ev.pointerId,
        keepView: ev.shiftKey || ev.ctrlKey || ev.metaKey };
      const vb = svg.getAttribute('viewBox');
      frozenViewBox = vb ? vb.split(' ').map(Number) : null;
      g.setPointerCapture(ev.pointerId);
      ev.preventDefault();
    });
    g.addEventListener('pointermove', (ev) => {
      if (!dragNode || dragNode.id !== n.id) return;
      const pt = svgPoint(ev);
      const dx = pt[0] - dragNode.start[0], dy = pt[1] - dragNode.start[1];
      if (!dragNode.moved && Math.hypot(dx, dy) < 4) return;
      dragNode.moved = true;
      g.classList.add('dragging');
      const np = [Math.round(dragNode.orig[0] + dx), Math.round(dragNode.orig[1] + dy)];
      localPos[n.id] = np;
      const keep = dragNode; dragNode = null; renderGraph(); dragNode = keep;   // redraw links
      const ng = $('node-' + n.id);
      if (ng) { ng.classList.add('dragging'); try { ng.setPointerCapture(dragNode.pointerId); } catch (e) { /* */ } dragNode.g = ng; }
    });
    const finish = async (ev) => {
      if (!dragNode || dragNode.id !== n.id) return;
      const d = dragNode;
      dragNode = null;
      frozenViewBox = null;
      if (!d.moved) {
        // click: view and select (like Nuke's number keys); Shift/Ctrl+click: select only
        const keep = d.keepView || (ev && (ev.shiftKey || ev.ctrlKey || ev.metaKey));
        selectNode(n.id, { view: !keep });
        if (graphStale) renderGraph();
        return;
      }
      const np = localPos[n.id];
      try {
        const r = await apiFetch('POST', '/api/position', { node: n.id, position: np });
        const j = await readJson(r);
        delete localPos[n.id];
        if (r.ok && j) applyState(j); else renderGraph();
      } catch (e) { renderGraph(); }
    };
    g.addEventListener('pointerup', finish);
    g.addEventListener('pointercancel', finish);
    return g;
  }
  function svgPoint(ev) {
    const m = svg.getScreenCTM();
    if (!m) return [ev.clientX, ev.clientY];
    const pt = new DOMPoint(ev.clientX, ev.clientY).matrixTransform(m.inverse());
    return [pt.x, pt.y];
  }
  new ResizeObserver(() => { if (S) renderGraph(); }).observe($('graph-panel'));

  // ---------------------------------------------------------------- parameters panel
  // Built from the state's params when the selected node (or its param list) changes; updated
  // in place otherwise, so a slider being dragged or a field being typed into is not replaced.
  let paramsBuiltFor = null;     // signature: node id + param names/types
  const paramRows = {};          // name -> { row, update(param), diagBox }

  function srgbEncode(v) { v = Math.min(1, Math.max(0, v)); return v <= 0.0031308 ? 12.92 * v : 1.055 * Math.pow(v, 1 / 2.4) - 0.055; }
  function srgbDecode(v) { return v <= 0.04045 ? v / 12.92 : Math.pow((v + 0.055) / 1.055, 2.4); }
  function linearToHex(c) {
    return '#' + [0, 1, 2].map((i) => Math.round(srgbEncode(+c[i] || 0) * 255).toString(16).padStart(2, '0')).join('');
  }
  function hexToLinear(hex) {
    const m = /^#?([0-9a-f]{2})([0-9a-f]{2})([0-9a-f]{2})$/i.exec(hex);
    if (!m) return null;
    return [1, 2, 3].map((i) => +srgbDecode(parseInt(m[i], 16) / 255).toFixed(6));
  }
  function colorArray(v) {
    if (Array.isArray(v)) return v.map(Number);
    if (typeof v === 'number') return [v, v, v];
    return [0, 0, 0];
  }
  function niceStep(x) {
    if (!(x > 0)) return 0.01;
    const p = Math.pow(10, Math.floor(Math.log10(x)));
    const m = x / p;
    return (m < 2 ? 1 : m < 5 ? 2 : 5) * p;
  }
  function sliderRange(p) {
    const v = typeof p.value === 'number' ? p.value : 0;
    const d = typeof p.default === 'number' ? p.default : v;
    const a = Math.max(1, 4 * Math.abs(v), 4 * Math.abs(d));
    // min == max (a server that sends 0, 0 for "no range") counts as no range
    const ranged = !(typeof p.min === 'number' && typeof p.max === 'number' && p.min === p.max);
    const hasMin = ranged && typeof p.min === 'number' && Number.isFinite(p.min);
    const hasMax = ranged && typeof p.max === 'number' && Number.isFinite(p.max);
    let lo = hasMin ? p.min : (Math.min(v, d) < 0 ? -a : 0);
    if (hasMin && p.min < -1000 * a) lo = Math.min(v, d) < 0 ? -a : Math.min(0, v, d);
    let hi = hasMax && p.max - lo <= 1000 * a ? p.max : (lo < 0 ? a : lo + a);
    if (hasMax) hi = Math.min(hi, p.max);
    if (v > hi) hi = v; if (v < lo) lo = v;
    if (hi <= lo) hi = lo + 1;
    return [lo, hi];
  }
  const sameValue = (a, b) => JSON.stringify(a) === JSON.stringify(b);

  // edits: at most one POST /api/param in flight; the newest value per param is sent after it
  const paramQueue = new Map();
  let paramInFlight = false;
  function sendParam(node, param, value) {
    paramQueue.delete(node + '\u0000' + param);
    paramQueue.set(node + '\u0000' + param, { node, param, value });
    pumpParams();
  }
  async function pumpParams() {
    if (paramInFlight || !paramQueue.size) return;
    const [k, e] = paramQueue.entries().next().value;
    paramQueue.delete(k);
    paramInFlight = true;
    const key = e.node + '.' + e.param;
    try {
      const r = await apiFetch('POST', '/api/param', { node: e.node, param: e.param, value: e.value });
      const j = await readJson(r);
      if (r.ok && j) {
        delete paramDiags[key];
        // the image of the new version is requested first, with no DOM work before it; the
        // panels follow after its paint (in place: the field or slider in use is not rebuilt)
        if (adoptState(j)) {
          if (imgTimer) { clearTimeout(imgTimer); imgTimer = null; }
          requestImage();
          renderPanelsSoon();
        }
      } else {
        paramDiags[key] = diagsOf(j, 'POST /api/param: HTTP ' + r.status).map((d) => Object.assign({ node: e.node, param: e.param }, d));
        renderParams(true);
        renderDiagnostics();
        renderGraph();
      }
    } catch (err) { /* the banner says it */ }
    paramInFlight = false;
    pumpParams();
  }

  function isBusy(input) {
    return input && (input.dataset.typing === '1' || input.dataset.dragging === '1');
  }
  function setVal(input, v) {
    if (!input || isBusy(input)) return;
    if (input.type === 'checkbox') input.checked = !!v;
    else if (input.value !== String(v)) input.value = String(v);
  }
  function watchTyping(input, commit) {
    input.addEventListener('input', () => { input.dataset.typing = '1'; });
    const done = () => { if (input.dataset.typing === '1') { input.dataset.typing = ''; commit(); } };
    input.addEventListener('change', done);
    input.addEventListener('blur', done);
    if (input.tagName !== 'TEXTAREA') {
      input.addEventListener('keydown', (ev) => {
        if (ev.key === 'Enter') { input.dataset.typing = '1'; done(); }
        else if (ev.key === 'Escape') { input.dataset.typing = ''; renderParams(true); input.blur(); }
      });
    }
  }

  function paramControl(node, p) {
    const id = 'param-' + p.name;
    const send = (v) => sendParam(node.id, p.name, v);
    const ctl = el('div', { class: 'ctl' });
    let update = () => {};
    const t = p.type;
    if (t === 'number' || t === 'integer') {
      const isInt = t === 'integer';
      const slider = el('input', { type: 'range', id: id + '-slider', title: p.doc || null });
      const num = el('input', { type: 'number', id, class: 'num', step: isInt ? '1' : 'any', title: p.doc || null });
      if (typeof p.min === 'number' && p.min !== p.max) num.min = String(p.min);
      if (typeof p.max === 'number' && p.min !== p.max) num.max = String(p.max);
      const setRange = (pp) => {
        const [lo, hi] = sliderRange(pp);
        slider.min = String(lo); slider.max = String(hi);
        slider.step = isInt ? '1' : String(niceStep((hi - lo) / 400));
      };
      slider.addEventListener('pointerdown', () => { slider.dataset.dragging = '1'; });
      const endDrag = () => { if (slider.dataset.dragging === '1') { slider.dataset.dragging = ''; } };
      slider.addEventListener('pointerup', endDrag);
      slider.addEventListener('change', endDrag);
      window.addEventListener('pointerup', endDrag);
      slider.addEventListener('input', () => {
        let v = parseFloat(slider.value);
        if (isInt) v = Math.round(v);
        num.value = String(v);
        send(v);
      });
      watchTyping(num, () => {
        const v = Number(num.value);
        if (num.value.trim() === '' || !Number.isFinite(v)) {
          paramDiags[node.id + '.' + p.name] = [{ severity: 'error', code: 'param-type', node: node.id, param: p.name,
            message: 'not a number: "' + num.value + '"' }];
          renderParams(true);
          return;
        }
        send(v);
      });
      update = (pp) => {
        if (!isBusy(slider)) setRange(pp);
        setVal(num, pp.value === null || pp.value === undefined ? '' : pp.value);
        if (typeof pp.value === 'number') setVal(slider, pp.value);
      };
      ctl.append(slider, num);
    } else if (t === 'boolean') {
      const cb = el('input', { type: 'checkbox', id, title: p.doc || null });
      cb.addEventListener('change', () => send(cb.checked));
      update = (pp) => setVal(cb, !!pp.value);
      ctl.append(cb);
    } else if (t === 'choice') {
      const sel = el('select', { id, title: p.doc || null });
      for (const c of p.choices || []) sel.append(el('option', { value: c, text: c }));
      sel.addEventListener('change', () => send(sel.value));
      update = (pp) => {
        if (![...sel.options].some((o) => o.value === String(pp.value))) sel.append(el('option', { value: String(pp.value), text: String(pp.value) }));
        setVal(sel, pp.value);
      };
      ctl.append(sel);
    } else if (t === 'color') {
      const picker = el('input', { type: 'color', id, title: (p.doc || '') + '\n(the picker shows sRGB; the values are scene-linear)' });
      const comps = [];
      let cur = colorArray(p.value);
      const n = () => Math.max(3, cur.length);
      const labels = ['R', 'G', 'B', 'A'];
      for (let i = 0; i < 4; i++) {
        const f = el('input', { type: 'number', id: id + '-' + i, class: 'num comp', step: 'any', title: labels[i] + ' (linear)' });
        watchTyping(f, () => {
          const v = Number(f.value);
          if (!Number.isFinite(v) || f.value.trim() === '') return;
          const arr = cur.length >= 3 ? cur.slice() : [cur[0], cur[0], cur[0]];
          arr[i] = v;
          cur = arr;
          send(arr);
        });
        comps.push(f);
      }
      picker.addEventListener('input', () => {
        const rgb = hexToLinear(picker.value);
        if (!rgb) return;
        const arr = cur.length === 4 ? rgb.concat([cur[3]]) : rgb;
        cur = arr;
        comps.forEach((f, i) => { if (i < arr.length) f.value = String(arr[i]); });
        send(arr);
      });
      update = (pp) => {
        cur = colorArray(pp.value);
        if (cur.length < 3) cur = [cur[0], cur[0], cur[0]];
        if (document.activeElement !== picker) setVal(picker, linearToHex(cur));
        comps.forEach((f, i) => { f.hidden = i >= n(); if (i < cur.length) setVal(f, +(+cur[i]).toPrecision(6)); });
      };
      ctl.append(picker, ...comps);
    } else if (t === 'size') {
      const wf = el('input', { type: 'number', id, class: 'num', step: '1', min: '0', title: 'width' });
      const hf = el('input', { type: 'number', id: id + '-h', class: 'num', step: '1', min: '0', title: 'height' });
      const commit = () => {
        const w = Number(wf.value), h = Number(hf.value);
        if (Number.isFinite(w) && Number.isFinite(h)) send([w, h]);
      };
      watchTyping(wf, commit); watchTyping(hf, commit);
      update = (pp) => {
        const v = Array.isArray(pp.value) ? pp.value : [0, 0];
        setVal(wf, v[0]); setVal(hf, v[1]);
      };
      ctl.append(wf, '×', hf);
    } else if (t === 'object') {
      const ta = el('textarea', { id, spellcheck: 'false', title: (p.doc || '') + '\n(JSON; applied when you leave the field)' });
      watchTyping(ta, () => {
        let v;
        try { v = JSON.parse(ta.value.trim() === '' ? '{}' : ta.value); } catch (e) {
          paramDiags[node.id + '.' + p.name] = [{ severity: 'error', code: 'json', node: node.id, param: p.name, message: 'not valid JSON: ' + e.message }];
          renderParams(true);
          return;
        }
        send(v);
      });
      update = (pp) => setVal(ta, JSON.stringify(pp.value === undefined ? {} : pp.value, null, 1));
      ctl.append(ta);
    } else {  // string, path, anything else: text
      const tf = el('input', { type: 'text', id, spellcheck: 'false', title: p.doc || null });
      watchTyping(tf, () => send(tf.value));
      update = (pp) => setVal(tf, pp.value === null || pp.value === undefined ? '' : (typeof pp.value === 'string' ? pp.value : JSON.stringify(pp.value)));
      ctl.append(tf);
    }
    return { ctl, update };
  }

  function renderParams(force) {
    const box = $('params');
    const n = nodeById(ui.selected);
    const sig = n ? n.id + '|' + (n.params || []).map((p) => p.name + ':' + p.type + ':' + JSON.stringify(p.choices || [])).join(',') : '';
    if (!n) {
      paramsBuiltFor = null;
      box.textContent = '';
      box.append(el('div', { class: 'empty', text: S && S.nodes.length ? 'Click a node in the graph to edit it.' : 'No nodes.' }));
      return;
    }
    if (sig !== paramsBuiltFor) {
      paramsBuiltFor = sig;
      for (const k of Object.keys(paramRows)) delete paramRows[k];
      box.textContent = '';
      const head = el('div', { class: 'node-head' },
        el('div', { class: 'title' }, n.id, el('span', { class: 'type', text: n.type + ' · ' + (n.kind || '') })),
        el('div', { class: 'doc', text: n.doc || '' }),
        el('div', { class: 'node-diags diag-list', id: 'node-diags' }));
      box.append(head);
      if (!(n.params || []).length) box.append(el('div', { class: 'empty', text: 'This node has no parameters.' }));
      for (const p of n.params || []) {
        const { ctl, update } = paramControl(n, p);
        const revert = el('button', { class: 'revert', id: 'revert-' + p.name, title: 'Revert to the value in the file', text: 'revert' });
        revert.addEventListener('click', () => sendParam(n.id, p.name, null));
        const diagBox = el('div', { class: 'diag-list', id: 'diag-' + p.name });
        const def = el('div', { class: 'default' });
        const row = el('div', { class: 'param', id: 'row-' + p.name, 'data-param': p.name },
          el('div', { class: 'row' }, el('label', { class: 'name', for: 'param-' + p.name, title: p.doc || p.name, text: p.name }), ctl, revert),
          def, diagBox);
        box.append(row);
        paramRows[p.name] = { row, update, diagBox, def };
      }
    }
    // in place update
    const nd = $('node-diags');
    if (nd) {
      nd.textContent = '';
      for (const d of allDiagnostics()) if (d.node === n.id && !d.param) nd.append(diagElement(d));
    }
    for (const p of n.params || []) {
      const pr = paramRows[p.name];
      if (!pr) continue;
      pr.update(p);
      pr.row.classList.toggle('edited', !!p.edited);
      const diags = (S.diagnostics || []).filter((d) => d.node === n.id && d.param === p.name)
        .concat(paramDiags[n.id + '.' + p.name] || []);
      pr.row.classList.toggle('has-error', diags.length > 0);
      pr.diagBox.textContent = '';
      for (const d of diags) pr.diagBox.append(diagElement(d));
      const dv = p.default === null || p.default === undefined ? '(required)' : JSON.stringify(p.default);
      const range = (typeof p.min === 'number' || typeof p.max === 'number') && p.min !== p.max ?
        '  range ' + (p.min ?? '−∞') + '..' + (p.max ?? '∞') : '';
      pr.def.textContent = p.edited || diags.length ? 'default ' + dv + range : '';
      pr.row.title = '';
    }
  }

  // ---------------------------------------------------------------- live reload
  let versionInFlight = false;
  async function pollVersion() {
    if (versionInFlight) return;
    versionInFlight = true;
    try {
      const r = await apiFetch('GET', '/api/version');
      const j = await readJson(r);
      if (r.ok && j && S && j.version !== S.version && !paramInFlight) await refreshState();
      else if (r.ok && !S) await refreshState();
    } catch (e) { /* banner shown */ }
    versionInFlight = false;
  }

  async function start() {
    if (!TOKEN) setBanner('This page has no token: open the URL that `inkpass view` printed (it ends in ?token=…).');
    resizeCanvas();
    try { await refreshState(); } catch (e) {
      showViewerMessage('The inkpass server is not reachable', [{ severity: 'error', code: 'network', message: String(e.message || e) }], true);
    }
    setInterval(pollVersion, 300);
  }
  start();
})();
