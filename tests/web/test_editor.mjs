// The editor in a real browser: Debian's chromium, driven headless by playwright-core.
// Run: VOXRIG_CLI=build/voxrig node --test tests/web/test_editor.mjs (ctest does).
// Timings (first load, slider step, limb release) are printed and written to
// $VOXRIG_WEB_TIMINGS when set; they are measured here, not asserted (the benchmarks hold goals).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn, execFileSync } from 'node:child_process';
import { mkdtempSync, existsSync, writeFileSync, readFileSync, readdirSync, rmSync } from 'node:fs';
import { createRequire } from 'node:module';
import { tmpdir } from 'node:os';
import { join, resolve, dirname } from 'node:path';
import { inflateSync } from 'node:zlib';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const require = createRequire(join(here, '../../web/package.json'));
const { chromium } = require('playwright-core');

const cli = resolve(process.env.VOXRIG_CLI || 'build/voxrig');
const work = mkdtempSync(join(tmpdir(), 'voxrig-web-'));
const run = (...args) => execFileSync(cli, args, { cwd: work, encoding: 'utf8' });
const timings = {};

let server, url, browser, page;

// Starts `voxrig edit` and resolves with the URL it prints.
function startEditor(args) {
  const p = spawn(cli, ['edit', ...args, '--no-browser'], { cwd: work, stdio: ['ignore', 'pipe', 'pipe'] });
  let err = '';
  p.stderr.on('data', (d) => { err += d; });
  return new Promise((res, rej) => {
    let out = '';
    p.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/^(http:\/\/127\.0\.0\.1:\d+\/\?token=[0-9a-f]+)$/m);
      if (m) res({ proc: p, url: m[1] });
    });
    p.on('exit', (code) => rej(new Error(`voxrig edit exited ${code}: ${err}`)));
  });
}

// Pixels of a PNG screenshot (8-bit RGB or RGBA, not interlaced): what chromium writes.
function decodePng(buf) {
  let pos = 8, w = 0, h = 0, ct = 0;
  const idat = [];
  while (pos < buf.length) {
    const len = buf.readUInt32BE(pos), type = buf.toString('ascii', pos + 4, pos + 8);
    const data = buf.subarray(pos + 8, pos + 8 + len);
    if (type === 'IHDR') { w = data.readUInt32BE(0); h = data.readUInt32BE(4); ct = data[9]; assert.equal(data[8], 8); }
    if (type === 'IDAT') idat.push(data);
    pos += 12 + len;
  }
  const bpp = ct === 6 ? 4 : 3, stride = w * bpp, raw = inflateSync(Buffer.concat(idat));
  const px = Buffer.alloc(h * stride);
  for (let y = 0; y < h; y++) {
    const f = raw[y * (stride + 1)], line = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    for (let x = 0; x < stride; x++) {
      const a = x >= bpp ? px[y * stride + x - bpp] : 0, b = y > 0 ? px[(y - 1) * stride + x] : 0;
      const c = x >= bpp && y > 0 ? px[(y - 1) * stride + x - bpp] : 0;
      let v = line[x];
      if (f === 1) v += a; else if (f === 2) v += b; else if (f === 3) v += (a + b) >> 1;
      else if (f === 4) { const p = a + b - c, pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c); v += pa <= pb && pa <= pc ? a : pb <= pc ? b : c; }
      px[y * stride + x] = v & 255;
    }
  }
  return { w, h, bpp, px };
}

const state = () => page.evaluate(() => window.voxrigEditor.state);
const idle = () => page.evaluate(() => window.voxrigEditor.idle());

before(async () => {
  run('generate', 'insect', '-o', 'insect.nrrd', '--quiet');
  ({ proc: server, url } = await startEditor(['insect.nrrd']));
  browser = await chromium.launch({
    executablePath: process.env.VOXRIG_CHROMIUM || '/usr/bin/chromium',
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--no-first-run', '--disable-quic',
           '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  page.on('pageerror', (e) => console.error('page error:', e.message));
  const t = Date.now();
  await page.goto(url);
  await page.waitForFunction(() => window.voxrigEditor && window.voxrigEditor.ready, null, { timeout: 30000 });
  timings.first_load_ms = Date.now() - t;
  timings.first_load_in_page_ms = await page.evaluate(() => window.voxrigEditor.timings.load);
});

after(async () => {
  if (browser) await browser.close();
  if (server && server.exitCode === null) server.kill('SIGINT');
  console.log('editor timings:', JSON.stringify(timings));
  if (process.env.VOXRIG_WEB_TIMINGS) writeFileSync(process.env.VOXRIG_WEB_TIMINGS, JSON.stringify(timings, null, 1));
  rmSync(work, { recursive: true, force: true });
});

test('the page loads the insect with its counts and no error', async () => {
  const s = await state();
  assert.equal(s.kind, 'volume');
  assert.equal(s.counts.object_voxels, JSON.parse(run('info', 'insect.nrrd', '--json')).object_voxels);
  assert.equal(await page.textContent('#c-skeletal'), s.counts.skeletal_voxels.toLocaleString('en-US'));
  assert.deepEqual(await page.evaluate(() => window.voxrigEditor.errors), []);
});

test('moving the thinness slider from 2.0 to 2.6 shows what voxrig skeleton --thinness 2.6 reports', async () => {
  // The editor opens on the rig; this and the next tests work on the plain tree.
  assert.equal((await state()).params.rig, true);
  await page.locator('#rig').uncheck();
  await idle();
  const want = JSON.parse(run('skeleton', 'insect.nrrd', '--thinness', '2.6', '-o', 'tp26.json', '--json')).skeletal_voxels;
  for (let tp = 2.0; tp <= 2.6 + 1e-9; tp += 0.05) await page.locator('#thinness').fill(tp.toFixed(2));
  await idle();
  const s = await state();
  assert.equal(s.params.thinness, 2.6);
  assert.equal(s.counts.skeletal_voxels, want);
  assert.equal(await page.textContent('#c-skeletal'), want.toLocaleString('en-US'));
  assert.equal(await page.evaluate(() => window.voxrigEditor.tree.nodes), want);
  const steps = await page.evaluate(() => window.voxrigEditor.timings.skeleton);
  timings.slider_step_ms_median = steps.slice().sort((a, b) => a - b)[steps.length >> 1];
  timings.slider_parts = (await page.evaluate(() => window.voxrigEditor.timings.skeletonParts)).at(-1);
  const frames = await page.evaluate(() => window.voxrigEditor.timings.frame);
  timings.frame_ms_median = frames.slice().sort((a, b) => a - b)[frames.length >> 1];
  // The slider moving is one undo step.
  assert.equal(s.undo, 1);
  await page.locator('#thinness').fill('2.00');
  await idle();
  assert.equal((await state()).params.thinness, 2.0);
});

test('bending the front-left leg at the hip regrows what voxrig pose + reconstruct give; undo restores', async () => {
  run('skeleton', 'insect.nrrd', '-o', 'tree.json', '--quiet');
  await page.evaluate(() => window.voxrigEditor.setView([0.25, 1.0, 0.9]));  // from the left, above
  // The front-left hip (84, 72.5, 67) and foot (105, 110.5, 34) of the built-in insect: the joint
  // is the node on the foot's way to the root nearest the hip; its knee-side neighbour comes before.
  const { joint, child } = await page.evaluate(() => {
    const t = window.voxrigEditor.tree, P = t.position;
    const near = (q) => { let b = 0, bd = Infinity; for (let i = 0; i < t.nodes; i++) { const d = (P[3 * i] - q[0]) ** 2 + (P[3 * i + 1] - q[1]) ** 2 + (P[3 * i + 2] - q[2]) ** 2; if (d < bd) { bd = d; b = i; } } return b; };
    const path = [];
    for (let n = near([105, 110.5, 34]); n >= 0; n = t.parent[n]) path.push(n);
    let k = 1, bd = Infinity;
    path.forEach((n, i) => { if (i === 0) return; const d = (P[3 * n] - 84) ** 2 + (P[3 * n + 1] - 72.5) ** 2 + (P[3 * n + 2] - 67) ** 2; if (d < bd) { bd = d; k = i; } });
    return { joint: path[k], child: path[k - 1] };
  });
  for (const n of [joint, child]) {
    const p = await page.evaluate((i) => window.voxrigEditor.project(i), n);
    await page.mouse.click(p.x, p.y);
  }
  assert.deepEqual(await page.evaluate(() => window.voxrigEditor.selection), { joint, child });
  const rest = (await state()).counts;
  await page.evaluate(() => window.voxrigEditor.rotateSelected([1, 0, 0], 60));
  const s = await state();
  timings.limb_release_ms = (await page.evaluate(() => window.voxrigEditor.timings.regrow)).at(-1);
  timings.limb_release_parts = (await page.evaluate(() => window.voxrigEditor.timings.regrowParts)).at(-1);
  writeFileSync(join(work, 'leg.json'), JSON.stringify({ rotations: [{ joint, child, axis: [1, 0, 0], angle: 60 }] }));
  run('pose', 'tree.json', '--pose', 'leg.json', '-o', 'posed.json', '--quiet');
  const want = JSON.parse(run('reconstruct', 'posed.json', '-o', 'posed.nrrd', '--json')).rebuilt_voxels;
  assert.equal(s.counts.posed_voxels, want);
  assert.notEqual(want, rest.posed_voxels);
  assert.equal(await page.textContent('#c-posed'), want.toLocaleString('en-US'));
  await page.keyboard.press('Control+z');
  await idle();
  await page.waitForFunction(() => window.voxrigEditor.state.pose.rotations.length === 0);
  const u = await state();
  assert.equal(u.counts.posed_voxels, rest.posed_voxels);
  assert.equal(u.counts.posed_voxels, u.counts.rest_voxels);
  assert.equal(u.redo, 1);
});

test('keyframes saved from the page are an animation voxrig animate plays', async () => {
  await page.evaluate(() => window.voxrigEditor.setKey(0));
  assert.equal((await state()).redo, 0);  // a new edit clears redo
  await page.evaluate(() => window.voxrigEditor.rotateSelected([1, 0, 0], -45));
  await page.evaluate(() => window.voxrigEditor.setKey(1));
  assert.deepEqual((await state()).keys, [0, 1]);
  await page.fill('#name', 'walk');
  await page.click('#save-anim');
  await page.waitForFunction(() => document.getElementById('banner').textContent.includes('saved'));
  assert.ok(existsSync(join(work, 'walk_anim.json')));
  const a = JSON.parse(run('animate', 'tree.json', '--anim', 'walk_anim.json', '-o', 'frames', '--format', 'nrrd', '--json'));
  assert.equal(a.frames, 25);
  assert.equal(readdirSync(join(work, 'frames')).length, 25);
  // A BVH export from the page, with its progress.
  await page.selectOption('#format', 'bvh');
  await page.click('#export');
  await page.waitForFunction(() => document.getElementById('jobtext').textContent.includes('wrote'));
  assert.match(readFileSync(join(work, 'walk.bvh'), 'utf8'), /^HIERARCHY/);
});

test('bad requests show a message in the page and the editor keeps working', async () => {
  const msg = await page.evaluate(() => window.voxrigEditor.rotateLimb(99999, 1, { axis: [1, 0, 0], angle: 10 }).then(() => 'ok', (e) => e.message));
  assert.match(msg, /node 99999 does not exist/);
  await page.fill('#name', 'no-such-folder/x');
  await page.selectOption('#format', 'glb');
  await page.click('#export');
  await page.waitForFunction(() => document.getElementById('banner').textContent.includes('not a folder'));
  assert.ok(await page.isVisible('#banner'));
  // Still working: the state answers and the counts are the same.
  const s = await state();
  assert.equal((await page.evaluate(() => fetch('/api/state?' + new URLSearchParams({ token: new URLSearchParams(location.search).get('token') })).then((r) => r.status))), 200);
  assert.equal(s.keys.length, 2);
});

test('a screenshot shows the object where it should be', async () => {
  await page.keyboard.press('Escape');
  await page.evaluate(() => window.voxrigEditor.setView([0.55, -1.0, 0.6]));
  const png = await page.locator('#view canvas').screenshot({ path: join(work, 'editor.png') });
  if (process.env.VOXRIG_WEB_SCREENSHOT) writeFileSync(process.env.VOXRIG_WEB_SCREENSHOT, png);
  const { w, h, bpp, px } = decodePng(png);
  const bg = [0x14, 0x16, 0x1a];
  const isObj = (x, y) => { const o = (y * w + x) * bpp; return Math.abs(px[o] - bg[0]) + Math.abs(px[o + 1] - bg[1]) + Math.abs(px[o + 2] - bg[2]) > 40; };
  let n = 0, x0 = w, x1 = 0, y0 = h, y1 = 0;
  for (let y = 0; y < h; y++) for (let x = 0; x < w; x++) if (isObj(x, y)) { n++; x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y); }
  assert.ok(n > 0.03 * w * h, `only ${n} object pixels of ${w * h}`);
  // The object's centre projects inside the drawn part, near the middle of the view.
  const c = await page.evaluate(() => window.voxrigEditor.project(window.voxrigEditor.objectCentre()));
  const box = await page.locator('#view canvas').boundingBox();
  const cx = Math.round(c.x - box.x), cy = Math.round(c.y - box.y);
  assert.ok(cx > x0 && cx < x1 && cy > y0 && cy < y1, `centre (${cx}, ${cy}) outside the object's pixels [${x0}..${x1}] x [${y0}..${y1}]`);
  assert.ok(Math.abs(cx - w / 2) < w * 0.1 && Math.abs(cy - h / 2) < h * 0.1);
  let near = 0;
  for (let y = cy - 10; y <= cy + 10; y++) for (let x = cx - 10; x <= cx + 10; x++) near += isObj(x, y) ? 1 : 0;
  assert.ok(near > 300, 'the middle of the object is drawn');
});

test('on the rig: its bones drawn, sliders for significance and bones, a bone picked and bent, one piece', async () => {
  const errorsBefore = await page.evaluate(() => window.voxrigEditor.errors.length);
  await page.locator('#rig').check();
  await idle();
  let s = await state();
  const tp = String(s.params.thinness);
  const want = JSON.parse(run('rig', 'insect.nrrd', '--thinness', tp, '-o', 'rig.json', '--json'));
  run('reconstruct', 'rig.json', '-o', 'rig.nrrd', '--quiet');
  const rebuilt = JSON.parse(run('info', 'rig.nrrd', '--json')).object_voxels;
  assert.equal(s.params.rig, true);
  assert.equal(s.counts.joints, want.joints);
  assert.equal(s.counts.rest_voxels, rebuilt);
  assert.equal(s.counts.pieces, 1);
  assert.match(await page.textContent('#c-joints'), new RegExp(`^${want.joints} · 1$`));
  assert.equal(await page.evaluate(() => window.voxrigEditor.tree.rig), true);
  // The significance slider: what voxrig rig --significance gives.
  const want2 = JSON.parse(run('rig', 'insect.nrrd', '--thinness', tp, '--significance', '2', '-o', 'rig2.json', '--json'));
  await page.locator('#significance').fill('2');
  await idle();
  s = await state();
  assert.equal(s.params.significance, 2);
  assert.equal(s.counts.joints, want2.joints);
  // The bone slider caps the bones.
  await page.locator('#bones').fill('6');
  await idle();
  s = await state();
  assert.ok(s.counts.joints <= 7, `${s.counts.joints} joints for 6 bones`);
  await page.locator('#bones').fill('48');
  await idle();
  // A click on a bone picks its limb: the longest bone's middle, on screen.
  const bone = await page.evaluate(() => {
    const e = window.voxrigEditor, t = e.tree;
    const P = (i) => [t.position[3 * i], t.position[3 * i + 1], t.position[3 * i + 2]];
    let best = null;
    for (const j of t.joints) {
      if (j.head == null || j.child < 0) continue;
      const a = P(j.head), b = P(j.node), L = Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
      if (!best || L > best.L) best = { L, j, mid: [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2, (a[2] + b[2]) / 2] };
    }
    const p = e.project(best.mid);
    return { x: p.x, y: p.y, head: best.j.head, child: best.j.child };
  });
  await page.mouse.click(bone.x, bone.y);
  const selection = await page.evaluate(() => window.voxrigEditor.selection);
  assert.equal(selection.joint, bone.head);
  assert.equal(selection.child, bone.child);
  // Bent by 40 degrees: the page's regrowth is the CLI's for the same pose, in one piece.
  await page.evaluate(() => window.voxrigEditor.rotateSelected([0, 0, 1], 40));
  await idle();
  s = await state();
  const pose = { format: 'voxrig-pose', rotations: s.pose.rotations };
  writeFileSync(join(work, 'rig_pose.json'), JSON.stringify(pose));
  run('pose', 'rig.json', '--pose', 'rig_pose.json', '-o', 'rig_posed.json', '--quiet');
  run('reconstruct', 'rig_posed.json', '-o', 'rig_posed.nrrd', '--quiet');
  const cmp = JSON.parse(run('compare', 'insect.nrrd', 'rig_posed.nrrd', '--json'));
  assert.equal(s.counts.posed_voxels, cmp.rebuilt);
  assert.equal(cmp.rebuilt_pieces, 1);
  await page.evaluate(() => window.voxrigEditor.setView([0.55, -1.0, 0.6]));
  const png = await page.locator('#view canvas').screenshot({ path: join(work, 'editor_rig.png') });
  if (process.env.VOXRIG_WEB_RIG_SCREENSHOT) writeFileSync(process.env.VOXRIG_WEB_RIG_SCREENSHOT, png);
  assert.equal(await page.evaluate(() => window.voxrigEditor.errors.length), errorsBefore);
});

test('a template rig: the page names its joints, a joint picked by name, a Mixamo walk loaded, retargeted and played', async () => {
  run('generate', 'figure', '-o', 'figure.nrrd', '--quiet');
  run('generate', 'walk', '-o', 'walk.bvh', '--quiet');
  const want = JSON.parse(run('rig', 'figure.nrrd', '--thinness', '2', '-o', 'figure_rig.json', '--json'));
  assert.equal(want.template, 'humanoid');
  const second = await startEditor(['figure.nrrd', '--thinness', '2']);
  const p2 = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  try {
    const errors = [];
    p2.on('pageerror', (e) => errors.push(e.message));
    await p2.goto(second.url);
    await p2.waitForFunction(() => window.voxrigEditor && window.voxrigEditor.ready, null, { timeout: 30000 });
    // It opens on the fitted template, its joints listed by their names.
    assert.equal(await p2.textContent('#c-template'), 'humanoid');
    const names = await p2.$$eval('#joint-list option', (o) => o.map((x) => x.textContent));
    const joints = JSON.parse(run('joints', 'figure_rig.json', '--json')).joints.map((j) => j.name);
    assert.deepEqual(names.slice(1).sort(), joints.slice().sort());
    for (const n of ['pelvis', 'knee.L', 'elbow.R', 'head.tip']) assert.ok(names.includes(n), n);
    // Picking "elbow.L" by name selects the upper arm: the shoulder and the elbow.
    const k = names.indexOf('elbow.L') - 1;
    await p2.selectOption('#joint-list', String(k));
    const sel = await p2.evaluate(() => window.voxrigEditor.selection);
    const tree = await p2.evaluate(() => window.voxrigEditor.tree.joints.map((j) => ({ name: j.name, child: j.child, head: j.head })));
    const elbow = tree.find((j) => j.name === 'elbow.L');
    assert.equal(sel.joint, elbow.head);
    assert.equal(sel.child, elbow.child);
    // Load animation with walk.bvh: retargeted by the Mixamo names, one key a frame, played.
    await p2.fill('#name', 'walk.bvh');
    await p2.click('#load-anim');
    await p2.waitForFunction(() => /frames, retargeted/.test(document.querySelector('#banner').textContent), null,
      { timeout: 30000 });
    assert.match(await p2.textContent('#banner'), /retargeted by the mixamo names/);
    await p2.waitForFunction(() => document.querySelector('#play').textContent === 'Stop', null, { timeout: 10000 });
    await p2.waitForFunction(() => Number(document.querySelector('#scrub').value) > 0.4, null, { timeout: 10000 });
    const shot = await p2.screenshot({ path: join(work, 'editor_walk.png') });
    if (process.env.VOXRIG_WEB_WALK_SCREENSHOT) writeFileSync(process.env.VOXRIG_WEB_WALK_SCREENSHOT, shot);
    const s = await p2.evaluate(() => window.voxrigEditor.state);
    const frames = JSON.parse(run('animate', 'figure_rig.json', '--anim', 'walk.bvh', '-o', 'walk_frames', '--format', 'nrrd',
      '--json', '--quiet'));
    assert.equal(s.keys.length, frames.frames);
    assert.deepEqual(errors, []);
  } finally {
    await p2.close();
    second.proc.kill('SIGINT');
  }
});
