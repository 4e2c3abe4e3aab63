// Opens the result pages of `uam run` (and of a campaign) in headless Chromium and checks
// the 3-D view: no console error, no network request, a drawn canvas, the slider, the
// payload, playback, the mouse, and keeps screenshots for people to look at.
//
// Environment: UAM_RESULTS (folder with the result folders; default ../../target/browser-out),
// UAM_SCREENSHOTS (default ../../target/browser-screenshots), CHROMIUM (default
// /usr/bin/chromium). Run through tests/browser/run.sh, which writes the results first.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';
import { chromium } from 'playwright-core';

const here = path.dirname(fileURLToPath(import.meta.url));
const results = process.env.UAM_RESULTS || path.resolve(here, '../../target/browser-out');
const shots = process.env.UAM_SCREENSHOTS || path.resolve(here, '../../target/browser-screenshots');
const executablePath = process.env.CHROMIUM || '/usr/bin/chromium';
const ARGS = [
  '--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking',
  '--disable-component-update', '--no-first-run', '--disable-quic', '--disable-sync',
];

let context;
let userDataDir;

before(async () => {
  fs.mkdirSync(shots, { recursive: true });
  userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'uam-chromium-'));
  context = await chromium.launchPersistentContext(userDataDir, {
    executablePath, headless: true, args: ARGS, viewport: { width: 1280, height: 1000 },
  });
});

after(async () => {
  if (context) await context.close();
  if (userDataDir) fs.rmSync(userDataDir, { recursive: true, force: true });
});

// Opens a page of the results, recording console errors and requests.
async function open(rel) {
  const file = path.join(results, rel);
  assert.ok(fs.existsSync(file), `${file} does not exist: run tests/browser/run.sh`);
  const page = await context.newPage();
  const errors = [];
  const requests = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('request', (r) => requests.push(r.url()));
  const href = pathToFileURL(file).href;
  await page.goto(href, { waitUntil: 'load' });
  await page.waitForSelector('.uam-view[data-ready="true"]', { timeout: 20000 });
  return { page, errors, requests, href };
}

// The canvas's pixels: how many differ from the background, and a hash of all of them.
function pixels(page) {
  return page.evaluate(() => {
    const c = document.querySelector('.uam-canvas');
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    const bg = [d[0], d[1], d[2]];
    let drawn = 0;
    let hash = 2166136261;
    for (let i = 0; i < d.length; i += 4) {
      if (d[i] !== bg[0] || d[i + 1] !== bg[1] || d[i + 2] !== bg[2]) drawn += 1;
      hash = Math.imul(hash ^ (d[i] | (d[i + 1] << 8) | (d[i + 2] << 16)), 16777619) >>> 0;
    }
    return { drawn, total: d.length / 4, hash, bg };
  });
}

async function setSlider(page, t) {
  await page.evaluate((v) => {
    const s = document.querySelector('.uam-slider');
    s.value = String(v);
    s.dispatchEvent(new Event('input', { bubbles: true }));
  }, t);
}

const state = (page) => page.evaluate(() => window.uamViews[0].state());
const timeReadout = async (page) => {
  const text = await page.locator('.uam-time').textContent();
  const m = /t = (-?[0-9.]+) s/.exec(text);
  assert.ok(m, `time read-out ${JSON.stringify(text)}`);
  return parseFloat(m[1]);
};

function noNetwork(o) {
  const other = o.requests.filter((u) => u !== o.href && !u.startsWith('data:'));
  assert.deepEqual(other, [], 'requests besides the page itself');
  assert.deepEqual(o.errors, [], 'console errors');
}

test('paper-payload: loads offline, draws, slider, payload, play, mouse', async () => {
  const o = await open('paper-payload/index.html');
  const { page } = o;
  await page.locator('.uam-view').scrollIntoViewIfNeeded();
  const first = await pixels(page);
  assert.deepEqual(first.bg, [251, 251, 253], 'the canvas is filled with its background');
  assert.ok(first.drawn > 0.01 * first.total, `canvas nearly blank: ${first.drawn} of ${first.total} pixels drawn`);
  let s = await state(page);
  assert.equal(s.t, 0);
  assert.equal(s.controllers.length, 2);
  assert.deepEqual(s.controllers.map((c) => c.name), ['NTSTW', 'ANTSTW']);
  // At rest at the start the arm hangs straight below the body: 0.1 + 0.15 + 0.05 m.
  for (const c of s.controllers) {
    assert.ok(Math.abs(c.base[2] - c.ee[2] - 0.30) < 0.005, `${c.name}: end effector ${c.ee} vs base ${c.base}`);
    assert.ok(Math.hypot(c.base[0] - c.ee[0], c.base[1] - c.ee[1]) < 0.005);
  }
  await page.locator('.uam-view').screenshot({ path: path.join(shots, 'paper-payload-start.png') });

  // A later time changes the picture and the read-out.
  await setSlider(page, 30);
  const later = await pixels(page);
  assert.notEqual(later.hash, first.hash, 'the picture at 30 s equals the one at 0 s');
  assert.equal(await page.locator('.uam-view').getAttribute('data-time'), '30.000');
  assert.equal(await timeReadout(page), 30);

  // The payload (at 50 s) is drawn only from its time on.
  await setSlider(page, 49.5);
  assert.equal(await page.locator('.uam-view').getAttribute('data-payload-drawn'), 'false');
  const before = await pixels(page);
  await setSlider(page, 55);
  assert.equal(await page.locator('.uam-view').getAttribute('data-payload-drawn'), 'true');
  s = await state(page);
  assert.ok(s.controllers.every((c) => c.payloadDrawn));
  assert.notEqual((await pixels(page)).hash, before.hash);
  const readout = await page.locator('.uam-readout tbody').textContent();
  assert.match(readout, /0\.025 kg since 50\.00 s/);
  assert.doesNotMatch(readout, /NaN/);
  await page.locator('.uam-view').screenshot({ path: path.join(shots, 'paper-payload-55s.png') });

  // Play advances the time read-out; pause stops it.
  await setSlider(page, 10);
  await page.locator('.uam-play').click();
  await page.waitForTimeout(800);
  await page.locator('.uam-play').click();
  const t1 = await timeReadout(page);
  assert.ok(t1 > 10.1, `after 0.8 s of play at 1x the time is ${t1}`);
  assert.equal((await state(page)).playing, false);
  await page.waitForTimeout(300);
  assert.equal(await timeReadout(page), t1, 'paused, the time stays');
  // At 8x it runs faster.
  await page.locator('.uam-speed').selectOption('8');
  assert.equal((await state(page)).speed, 8);
  await page.locator('.uam-play').click();
  await page.waitForTimeout(800);
  await page.locator('.uam-play').click();
  const t2 = await timeReadout(page);
  assert.ok(t2 - t1 > 2.0, `0.8 s of play at 8x advanced ${t2 - t1} s`);
  await page.locator('.uam-speed').selectOption('0.25');
  assert.equal((await state(page)).speed, 0.25);

  // Orbit by dragging, zoom with the wheel: both change the picture.
  await setSlider(page, 45);
  const box = await page.locator('.uam-canvas').boundingBox();
  const a = await pixels(page);
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2 + 120, box.y + box.height / 2 + 40, { steps: 5 });
  await page.mouse.up();
  const b = await pixels(page);
  assert.notEqual(b.hash, a.hash, 'dragging did not turn the view');
  await page.mouse.wheel(0, 400);
  await page.waitForTimeout(100);
  const c = await pixels(page);
  assert.notEqual(c.hash, b.hash, 'the wheel did not zoom');
  await page.locator('.uam-view').screenshot({ path: path.join(shots, 'paper-payload-orbit.png') });
  // Reset view, then the whole flight.
  await page.locator('.uam-reset').click();
  await page.locator('.uam-camera').selectOption('whole');
  assert.equal((await state(page)).camera, 'whole');
  await page.locator('.uam-view').screenshot({ path: path.join(shots, 'paper-payload-whole.png') });

  // Hiding a controller changes the picture; hiding all leaves the scene.
  await page.locator('.uam-camera').selectOption('follow');
  const d = await pixels(page);
  await page.locator('.uam-show').nth(0).uncheck();
  s = await state(page);
  assert.deepEqual(s.controllers.map((x) => x.visible), [false, true]);
  assert.notEqual((await pixels(page)).hash, d.hash);
  noNetwork(o);
  await page.close();
});

test('paper-free: the 40 s transition, keyboard', async () => {
  const o = await open('paper-free/index.html');
  const { page } = o;
  await setSlider(page, 40.5);
  const s = await state(page);
  assert.equal(s.payloadDrawn, false);
  await page.locator('.uam-view').screenshot({ path: path.join(shots, 'paper-free-40s.png') });
  await page.locator('.uam-canvas').focus();
  await page.keyboard.press('Shift+ArrowRight');
  assert.ok(Math.abs((await state(page)).t - 41.5) < 1e-9);
  await page.keyboard.press('ArrowLeft');
  assert.ok(Math.abs((await state(page)).t - (41.5 - 1 / 30)) < 1e-9);
  noNetwork(o);
  await page.close();
});

test('paper-printed: diverged runs end where they stopped', async () => {
  const o = await open('paper-printed/index.html');
  const { page } = o;
  const s0 = await state(page);
  assert.equal(s0.controllers.length, 4);
  assert.equal(s0.tEnd, 60);
  await setSlider(page, 30);
  const readout = await page.locator('.uam-readout tbody').textContent();
  // The two printed readings diverge at about 18 s; the swapped ones fly on.
  const ended = readout.match(/ended at 18\.[0-9]+ s \(diverged/g) || [];
  assert.equal(ended.length, 2, readout);
  assert.match(readout, /flying/);
  assert.doesNotMatch(readout, /NaN/);
  const p = await pixels(page);
  assert.ok(p.drawn > 0.01 * p.total);
  await setSlider(page, 18.2);
  await page.locator('.uam-view').screenshot({ path: path.join(shots, 'paper-printed-18s.png') });
  noNetwork(o);
  await page.close();
});

test('campaign smoke: the worst case of each controller', async () => {
  const o = await open('smoke/index.html');
  const { page } = o;
  const s0 = await state(page);
  assert.deepEqual(s0.controllers.map((c) => c.name.replace(/ \(case [0-9]+\)$/, '')), ['NTSTW', 'ANTSTW', 'PD', 'TSM']);
  const items = await page.locator('ul li').allTextContents();
  assert.equal(items.filter((t) => /case [0-9]+, /.test(t)).length, 4, items.join('\n'));
  // Each case has its own payload time: its payload is drawn from then on, not before.
  // (A run that diverged before its payload time has none.)
  let checked = 0;
  for (const [i, c] of s0.controllers.entries()) {
    if (!c.payload) {
      assert.match(c.status, /diverged/, `${c.name} completed without its payload`);
      continue;
    }
    checked += 1;
    await setSlider(page, c.payload.time - 0.5);
    assert.equal((await state(page)).controllers[i].payloadDrawn, false, c.name);
    await setSlider(page, c.payload.time + 0.5);
    assert.equal((await state(page)).controllers[i].payloadDrawn, true, c.name);
  }
  assert.ok(checked >= 2, `only ${checked} worst cases reach their payload`);
  const p = await pixels(page);
  assert.ok(p.drawn > 0.01 * p.total);
  await page.locator('.uam-camera').selectOption('whole');
  await page.locator('.uam-view').screenshot({ path: path.join(shots, 'smoke-worst-cases.png') });
  noNetwork(o);
  await page.close();
});

test('robot campaign: the worst case of each controller on quad-arm3', async () => {
  const o = await open('quad-arm3-robustness/index.html');
  const { page } = o;
  await page.locator('.uam-view').scrollIntoViewIfNeeded();
  const s0 = await state(page);
  assert.deepEqual(s0.controllers.map((c) => c.name.replace(/ \(case [0-9]+\)$/, '')), ['NTSTW', 'PD']);
  const items = (await page.locator('ul li').allTextContents()).filter((t) => /case [0-9]+, /.test(t));
  assert.equal(items.length, 2, items.join('\n'));
  const head = await page.locator('.uam-readout thead').textContent();
  assert.match(head, /thrusts u1\.\.u4 \(N\)/);
  const first = await pixels(page);
  assert.ok(first.drawn > 0.01 * first.total, `canvas nearly blank: ${first.drawn} of ${first.total} pixels drawn`);
  for (const [i, c] of s0.controllers.entries()) {
    assert.equal(c.status, 'completed', c.name);
    assert.equal(c.tEnd, 20, c.name);
    // At t = 0 the base is at its case's start (the varied initial.xi.x of its list item),
    // 1.5 m up, the gripper below it.
    const item = items.find((t) => t.startsWith(c.name.replace(/ \(case ([0-9]+)\)$/, ': case $1,')));
    assert.ok(item, `no list item of ${c.name}: ${items.join('\n')}`);
    const x0 = parseFloat(/initial\.xi\.x = (-?[0-9.e-]+)/.exec(item)[1]);
    assert.ok(Math.abs(c.base[0] - x0) < 1e-3, `${c.name}: base ${c.base} vs x0 ${x0}`);
    assert.ok(Math.abs(c.base[2] - 1.5) < 1e-3, `${c.name}: base ${c.base}`);
    assert.ok(c.ee[2] < c.base[2], `${c.name}: end effector ${c.ee} vs base ${c.base}`);
    // Its payload is drawn from its own case's time on, not before.
    assert.ok(c.payload, `${c.name} has no payload`);
    await setSlider(page, c.payload.time - 0.5);
    assert.equal((await state(page)).controllers[i].payloadDrawn, false, c.name);
    await setSlider(page, c.payload.time + 0.5);
    assert.equal((await state(page)).controllers[i].payloadDrawn, true, c.name);
  }
  const later = await pixels(page);
  assert.notEqual(later.hash, first.hash, 'the picture later equals the one at 0 s');
  const readout = await page.locator('.uam-readout tbody').textContent();
  assert.doesNotMatch(readout, /NaN/);
  await page.locator('.uam-camera').selectOption('whole');
  await page.locator('.uam-view').screenshot({ path: path.join(shots, 'quad-arm3-worst-cases.png') });
  noNetwork(o);
  await page.close();
});

test('any robot: the test hexarotor with its arm (uam animate --robot --html)', async () => {
  const o = await open('hexarm/index.html');
  const { page } = o;
  await page.locator('.uam-view').scrollIntoViewIfNeeded();
  const first = await pixels(page);
  assert.ok(first.drawn > 0.01 * first.total, `canvas nearly blank: ${first.drawn} of ${first.total} pixels drawn`);
  const s0 = await state(page);
  assert.equal(s0.controllers.length, 1);
  assert.equal(s0.tEnd, 4);
  // At t = 0 the base is at (0, 0, 1); the arm hangs below it (shoulder pitched 0.6 rad down,
  // the slide out 5 cm): the gripper 0.06 + 0.04 + 0.25 sin(0.6) + ... below the base.
  const c = s0.controllers[0];
  assert.ok(Math.abs(c.base[2] - 1) < 1e-3, `base ${c.base}`);
  assert.ok(c.ee[2] < c.base[2] - 0.2, `end effector ${c.ee} vs base ${c.base}`);
  const head = await page.locator('.uam-readout thead').textContent();
  assert.match(head, /thrusts u1\.\.u6 \(N\)/);
  let readout = await page.locator('.uam-readout tbody').textContent();
  assert.match(readout, /shoulder_yaw 0\.0, shoulder_pitch 34\.4, slide 0\.050 m/);
  assert.doesNotMatch(readout, /NaN/);
  await page.locator('.uam-view').screenshot({ path: path.join(shots, 'hexarm-start.png') });
  await setSlider(page, 2.5);
  const later = await pixels(page);
  assert.notEqual(later.hash, first.hash, 'the picture at 2.5 s equals the one at 0 s');
  readout = await page.locator('.uam-readout tbody').textContent();
  assert.doesNotMatch(readout, /NaN/);
  await page.locator('.uam-view').screenshot({ path: path.join(shots, 'hexarm-2.5s.png') });
  await page.locator('.uam-camera').selectOption('whole');
  await page.locator('.uam-view').screenshot({ path: path.join(shots, 'hexarm-whole.png') });
  noNetwork(o);
  await page.close();
});
