// The joint panel: the tree of joints of the selected scene, the selected joint's local
// and world transform at the current frame, and its rotation channels over the clip.
// Every number shown comes from the core (api.joint); this file only lays them out.

const el = (tag, attrs = {}, ...kids) => {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'class') e.className = v;
    else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v);
  }
  for (const k of kids) e.append(k);
  return e;
};

export function jointTree(container, meta, selected, onSelect) {
  container.replaceChildren();
  const children = meta.joints.map(() => []);
  meta.joints.forEach((j, i) => { if (j.parent >= 0) children[j.parent].push(i); });
  const item = (i) => {
    const j = meta.joints[i];
    const label = el('button', {
      class: 'joint' + (i === selected ? ' selected' : '') + (j.endSite ? ' end' : ''),
      'data-joint': String(i),
      title: j.endSite ? 'end site' : `rotation order ${j.axes}`,
      onclick: () => onSelect(i),
    }, j.name);
    const li = el('li', {}, label);
    if (children[i].length) li.append(el('ul', {}, ...children[i].map(item)));
    return li;
  };
  const roots = meta.joints.map((j, i) => i).filter((i) => meta.joints[i].parent < 0);
  container.append(el('ul', { class: 'tree' }, ...roots.map(item)));
}

const fmt = (x) => (Math.abs(x) < 5e-5 ? 0 : x).toFixed(4);
const vec = (a) => a.map(fmt).join('  ');

/** The transform of the selected joint at frame `f` of its track (26 floats a frame). */
export function jointInfo(container, meta, joint, track, f) {
  if (joint < 0 || !track) {
    container.textContent = 'Click a joint in the tree to see its transforms.';
    return;
  }
  const o = 26 * f, t = track.subarray(o, o + 26);
  const axes = meta.joints[joint].axes;
  const w = t.subarray(10, 26);
  const rows = [0, 1, 2, 3].map((r) => vec([w[r], w[4 + r], w[8 + r], w[12 + r]]));
  container.replaceChildren(
    el('h3', {}, meta.joints[joint].name),
    el('div', { class: 'kv' }, 'local translation'), el('pre', {}, vec([t[0], t[1], t[2]])),
    el('div', { class: 'kv' }, 'local rotation (x y z w)'), el('pre', {}, vec([t[3], t[4], t[5], t[6]])),
    el('div', { class: 'kv' }, `local rotation, ${axes} Euler (deg)`), el('pre', {}, vec([t[7], t[8], t[9]])),
    el('div', { class: 'kv' }, 'world position'), el('pre', {}, vec([w[12], w[13], w[14]])),
    el('div', { class: 'kv' }, 'world matrix'), el('pre', {}, rows.join('\n')),
  );
}

const CURVE_COLORS = ['#ff5a5a', '#4fd16b', '#5a9dff'];

/** The Euler angles of the selected joint over the clip, with a cursor at frame `f`. */
export function plotChannels(canvas, meta, joint, track, f) {
  const ctx = canvas.getContext('2d');
  const dpr = window.devicePixelRatio || 1;
  const wCss = canvas.clientWidth || 300, hCss = canvas.clientHeight || 140;
  if (canvas.width !== Math.round(wCss * dpr)) { canvas.width = Math.round(wCss * dpr); canvas.height = Math.round(hCss * dpr); }
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, wCss, hCss);
  if (joint < 0 || !track) return;
  const frames = track.length / 26;
  let lo = Infinity, hi = -Infinity;
  for (let i = 0; i < frames; i++) for (let c = 0; c < 3; c++) { const v = track[26 * i + 7 + c]; lo = Math.min(lo, v); hi = Math.max(hi, v); }
  if (hi - lo < 1) { lo -= 0.5; hi += 0.5; }
  const pad = 4, left = 34;
  const x = (i) => left + (wCss - left - pad) * (frames > 1 ? i / (frames - 1) : 0);
  const y = (v) => pad + (hCss - 2 * pad) * (1 - (v - lo) / (hi - lo));
  ctx.font = '10px sans-serif';
  ctx.fillStyle = '#999';
  ctx.fillText(hi.toFixed(0) + '°', 2, pad + 8);
  ctx.fillText(lo.toFixed(0) + '°', 2, hCss - pad);
  const axes = meta.joints[joint].axes;
  for (let c = 0; c < 3; c++) {
    ctx.strokeStyle = CURVE_COLORS[c];
    ctx.beginPath();
    for (let i = 0; i < frames; i++) {
      const v = track[26 * i + 7 + c];
      if (i === 0) ctx.moveTo(x(i), y(v)); else ctx.lineTo(x(i), y(v));
    }
    ctx.stroke();
    ctx.fillStyle = CURVE_COLORS[c];
    ctx.fillText(axes[c], left + 4 + 12 * c, hCss - pad);
  }
  ctx.strokeStyle = '#fff';
  ctx.beginPath();
  ctx.moveTo(x(f), pad);
  ctx.lineTo(x(f), hCss - pad);
  ctx.stroke();
}
