// The editor's HTTP API (docs/edit-api.md): every request carries the session's token.
const token = new URLSearchParams(location.search).get('token') || '';

export class ApiError extends Error {}

async function answer(res) {
  if (res.ok) return res;
  let msg = `${res.status} ${res.statusText}`;
  try {
    const j = await res.json();
    if (j.error) msg = j.error;
  } catch { /* not JSON */ }
  throw new ApiError(msg);
}

function url(path, params = {}) {
  const q = new URLSearchParams({ ...params, token });
  return `${path}?${q}`;
}

export async function get(path, params) {
  const res = await answer(await fetch(url(path, params)));
  return res.json();
}

export async function post(path, body = {}) {
  const res = await answer(await fetch(url(path), {
    method: 'POST',
    headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify(body),
  }));
  return res.json();
}

export async function bytes(path, params) {
  const res = await answer(await fetch(url(path, params)));
  return res.arrayBuffer();
}

/// Decodes a "VXM1" mesh: world positions (Float32Array, xyz) and triangle indices (Uint32Array).
export function decodeMesh(buf) {
  const dv = new DataView(buf);
  const magic = String.fromCharCode(dv.getUint8(0), dv.getUint8(1), dv.getUint8(2), dv.getUint8(3));
  if (magic !== 'VXM1') throw new ApiError('the server sent something that is not a mesh');
  const nv = dv.getUint32(4, true), nt = dv.getUint32(8, true);
  const lo = [dv.getFloat32(12, true), dv.getFloat32(16, true), dv.getFloat32(20, true)];
  const hi = [dv.getFloat32(24, true), dv.getFloat32(28, true), dv.getFloat32(32, true)];
  const q = new Uint16Array(buf, 36, nv * 3);
  const pos = new Float32Array(nv * 3);
  for (let i = 0; i < nv * 3; i++) {
    const a = i % 3;
    pos[i] = lo[a] + (q[i] / 65535) * (hi[a] - lo[a]);
  }
  const off = 36 + nv * 6 + ((4 - ((nv * 6) % 4)) % 4);
  const index = new Uint32Array(buf, off, nt * 3);
  return { positions: pos, index, lo, hi };
}
