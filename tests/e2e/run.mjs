// End-to-end test of the sketch pad: `sketch2mocap serve` on the sample database, driven
// in Debian's headless Chromium through playwright-core. It draws the strokes of
// data/sketches/walk.json with the mouse, waits for the matches after every stroke,
// checks that the walk clip is listed, plays it, adds two ranges to the timeline,
// blends them and checks the downloaded BVH.
//
//   node tests/e2e/run.mjs --app build/app/sketch2mocap [--screenshot docs/sketchpad.png]
//                          [--chromium /usr/bin/chromium] [--timeout 180] [--web web]
//
// Exit codes: 0 passed, 1 failed, 77 skipped (no Chromium, or no `npm ci` in tests/e2e).
// It stops the server and the browser by itself, also when it fails or times out.

import { spawn } from 'node:child_process';
import { existsSync, mkdtempSync, readFileSync, rmSync, mkdirSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const SKIP = 77;
const here = dirname(fileURLToPath(import.meta.url));
const root = resolve(here, '..', '..');

function option(name, fallback) {
  const i = process.argv.indexOf(`--${name}`);
  return i > 0 && i + 1 < process.argv.length ? process.argv[i + 1] : fallback;
}
const app = resolve(option('app', join(root, 'build', 'app', 'sketch2mocap')));
const chromiumPath = option('chromium', process.env.CHROMIUM || '/usr/bin/chromium');
const screenshot = option('screenshot', null);
const timeoutS = Number(option('timeout', '180'));
const webDir = option('web', null);  // serve the page from this folder instead of the built-in copy

const log = (...a) => console.log('[e2e]', ...a);
function skip(why) {
  console.log(`SKIP: ${why}`);
  process.exit(SKIP);
}

if (!existsSync(chromiumPath)) skip(`no Chromium at ${chromiumPath} (apt-get install chromium, or --chromium PATH)`);
if (!existsSync(app)) {
  console.error(`FAIL: no sketch2mocap binary at ${app} (build it, or --app PATH)`);
  process.exit(1);
}
let chromium;
try {
  ({ chromium } = await import('playwright-core'));
} catch (e) {
  skip(`playwright-core is not installed: run \`npm ci\` in tests/e2e (${e.code || e.message})`);
}

const work = mkdtempSync(join(tmpdir(), 's2m-e2e-'));
const children = [];
let context = null;

async function cleanup() {
  if (context) await context.close().catch(() => {});
  context = null;
  for (const c of children) if (c.exitCode === null) c.kill('SIGKILL');
  rmSync(work, { recursive: true, force: true });
}
// Whatever happens, the test ends: a watchdog kills what it started.
const watchdog = setTimeout(async () => {
  console.error(`FAIL: timed out after ${timeoutS} s`);
  await cleanup();
  process.exit(1);
}, timeoutS * 1000);

function run(args) {
  return new Promise((ok, fail) => {
    const p = spawn(app, args, { stdio: ['ignore', 'pipe', 'pipe'] });
    children.push(p);
    let out = '';
    p.stdout.on('data', (d) => (out += d));
    p.stderr.on('data', (d) => (out += d));
    p.on('exit', (code) => (code === 0 ? ok(out) : fail(new Error(`sketch2mocap ${args[0]} exited ${code}:\n${out}`))));
  });
}

function startServer(db) {
  return new Promise((ok, fail) => {
    const args = ['serve', db, '--port', '0', '--backend', 'cpu', ...(webDir ? ['--web', resolve(webDir)] : [])];
    const p = spawn(app, args, { stdio: ['ignore', 'ignore', 'pipe'] });
    children.push(p);
    let err = '';
    p.stderr.on('data', (d) => {
      err += d;
      const m = /serving the sketch pad at (http:\/\/127\.0\.0\.1:\d+\/)/.exec(err);
      if (m && !p.url) {
        p.url = m[1];
        ok(p);
      }
    });
    p.log = () => err;
    p.on('exit', (code) => { if (!p.url) fail(new Error(`serve exited ${code}:\n${err}`)); });
  });
}

function check(condition, message) {
  if (!condition) throw new Error(message);
  log('ok:', message);
}

async function main() {
  const db = join(work, 'sample.s2m');
  await run(['index', join(root, 'data', 'sample'), '-o', db, '-q']);
  // An error model beside it, as scripts/main-job.sh fits one: every card shows its estimate.
  await run(['eval', db, '--leave-out', 'each', '--input', 'strokes', '--queries', '40', '--cost', 'points',
    '--calibrate', '--json']);
  const server = await startServer(db);
  log('server at', server.url);

  const profile = join(work, 'profile');
  const downloads = join(work, 'downloads');
  mkdirSync(downloads);
  context = await chromium.launchPersistentContext(profile, {
    executablePath: chromiumPath,
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport: { width: 1440, height: 1000 },
    deviceScaleFactor: 1,
    acceptDownloads: true,
    downloadsPath: downloads,
  });
  const page = context.pages()[0] || (await context.newPage());
  let lastQuery = null;  // the page's last /api/query answer
  page.on('response', async (r) => {
    if (r.url().endsWith('/api/query') && r.ok()) lastQuery = await r.json().catch(() => null);
  });
  const pageErrors = [];
  page.on('pageerror', (e) => pageErrors.push(e.message));
  page.on('console', (m) => { if (m.type() === 'error') pageErrors.push(m.text()); });

  await page.goto(server.url);
  await page.waitForSelector('body[data-ready="1"]', { timeout: 20000 });
  check((await page.textContent('#db-summary')).includes('8 clips'), 'the page shows the sample database (8 clips)');

  // Draw data/sketches/walk.json stroke by stroke, in canvas units mapped onto the page.
  const sketch = JSON.parse(readFileSync(join(root, 'data', 'sketches', 'walk.json'), 'utf8'));
  const box = await page.locator('#sketch').boundingBox();
  const toPage = ([x, y]) => [box.x + (x * box.width) / sketch.width, box.y + (y * box.height) / sketch.height];
  const listed = () => page.$$eval('#results .result', (els) => els.map((e) => e.dataset.clip));
  // One stroke with the mouse, then the answer to the query it sends.
  const draw = async (points) => {
    const before = Number((await page.getAttribute('body', 'data-answered')) || 0);
    const pts = points.map(toPage);
    await page.mouse.move(...pts[0]);
    await page.mouse.down();
    for (let i = 1; i < pts.length; ++i) {
      // Several mouse events per point, as a hand makes them.
      const [x0, y0] = pts[i - 1], [x1, y1] = pts[i];
      for (let k = 1; k <= 3; ++k) await page.mouse.move(x0 + ((x1 - x0) * k) / 3, y0 + ((y1 - y0) * k) / 3);
    }
    await page.mouse.up();
    await page.waitForFunction((n) => Number(document.body.dataset.answered || 0) > n && document.body.dataset.busy === '0',
      before, { timeout: 30000 });
  };
  const strokes = sketch.poses[0].strokes;
  for (let s = 0; s < strokes.length; ++s) {
    await draw(strokes[s].points);
    const clips = await listed();
    log(`stroke ${s + 1} (${strokes[s].part}): ${clips.length} matches, first ${clips.slice(0, 3).join(', ')}`);
    check(clips.length > 0, `matches are listed after stroke ${s + 1}`);
  }
  const clips = await page.$$eval('#results .result', (els) => els.map((e) => e.dataset.clip));
  check(clips.includes('walk'), 'the walk clip is listed');
  check(clips[0] === 'walk', 'the walk clip is the best match');
  // The estimated error on every card, and variety's promotions marked as the answer says.
  const cards = await page.$$eval('#results .result', (els) => els.map((e) => ({
    clip: e.dataset.clip, estimate: !!e.querySelector('.estimate'), promoted: !!e.querySelector('.promoted') })));
  check(cards.every((c) => c.estimate), `every card shows the estimated error (${cards.length} cards)`);
  const answered = lastQuery && lastQuery.poses ? lastQuery.poses[0].results : [];
  check(answered.length === cards.length && answered.every((r, i) => r.clip === cards[i].clip &&
    r.promoted === cards[i].promoted && typeof r.error_estimate_deg === 'number'),
  `the cards mark the results variety promoted (${answered.filter((r) => r.promoted).map((r) => r.clip).join(', ') || 'none'})`);
  check(await page.isVisible('#parts li.done:nth-child(6)'), 'all six strokes are marked drawn');

  // Play the walk from its matched camera; mark 0.2-1.0 s; add it.
  await page.click('#results .result[data-clip="walk"]');
  await page.waitForFunction(() => document.body.dataset.clip === 'walk', null, { timeout: 20000 });
  check(!(await page.isDisabled('#scrubber')), 'the clip plays with a scrubber');
  const setRange = async (start, end) => {
    await page.fill('#range-start', String(start));
    await page.dispatchEvent('#range-start', 'change');
    await page.fill('#range-end', String(end));
    await page.dispatchEvent('#range-end', 'change');
  };
  await setRange(0.2, 1.0);
  await page.click('#add-range');
  // A second range: the second match, 0.5-1.5 s.
  const second = clips.find((c) => c !== 'walk');
  await page.click(`#results .result[data-clip="${second}"]`);
  await page.waitForFunction((c) => document.body.dataset.clip === c, second, { timeout: 20000 });
  await setRange(0.5, 1.5);
  await page.click('#add-range');
  const rows = await page.$$eval('#ranges tbody tr', (trs) =>
    trs.map((tr) => [...tr.querySelectorAll('input')].map((i) => Number(i.value))));
  check(rows.length === 2, `two ranges on the timeline (walk, ${second})`);
  check((await page.$$('#lanes .zone.overlap')).length === 1, 'the timeline shows their overlap as a transition');
  const end = Math.max(...rows.map(([start, stop, at]) => at + (stop - start)));

  // Blend, preview, download.
  await page.click('#blend');
  await page.waitForFunction(() => !document.getElementById('download').disabled, null, { timeout: 30000 });
  check((await page.textContent('#player-title')).includes('blend'), 'the blend plays in the player');
  const [download] = await Promise.all([page.waitForEvent('download', { timeout: 20000 }), page.click('#download')]);
  const file = join(downloads, 'blend.bvh');
  await download.saveAs(file);
  const bvh = readFileSync(file, 'utf8');
  check(download.suggestedFilename().endsWith('.bvh'), `the download is a BVH (${download.suggestedFilename()})`);
  check(bvh.startsWith('HIERARCHY'), 'the BVH starts with HIERARCHY');
  const frames = Number(/Frames:\s*(\d+)/.exec(bvh)?.[1]);
  const want = Math.round(end * 30) + 1;
  check(frames === want, `the BVH has ${want} frames (${end.toFixed(2)} s at 30 fps), found ${frames}`);
  const motion = bvh.slice(bvh.indexOf('Frame Time:')).trim().split('\n').slice(1);
  const channels = [...bvh.matchAll(/CHANNELS (\d+)/g)].reduce((a, m) => a + Number(m[1]), 0);
  check(motion.length === frames && motion.every((l) => l.trim().split(/\s+/).length === channels),
    `every frame has ${channels} values`);

  if (screenshot) {
    // Pause on a frame and show the best match over the sketch.
    await page.evaluate(() => document.getElementById('play').click());
    await page.hover('#results .result[data-clip="walk"]');
    mkdirSync(dirname(resolve(screenshot)), { recursive: true });
    await page.screenshot({ path: resolve(screenshot), fullPage: true });
    log('screenshot:', resolve(screenshot));
  }
  // The curve tool and a second key-pose canvas, when the engine matches curves and
  // combines key poses.
  const features = await page.evaluate(() => fetch('/api/database').then((r) => r.json()).then((d) => d.features));
  if (features.curves) {
    await page.click('#tool-curve');
    await page.selectOption('#curve-joint', 'right_hand');
    await draw([[366, 300], [380, 292], [396, 288], [412, 290], [426, 296]]);
    check((await page.textContent('#query-status')).includes('1 curve combined'), 'a drawn curve joins the query');
    check((await listed()).length > 0, 'matches are listed for the pose and its curve');
    await page.click('#tool-pose');
  }
  // A ground line under the walk's feet joins the query as "ground"; the walk stands on
  // it, so it stays the best match.
  const groundBodies = [];
  const onRequest = (r) => { if (r.url().endsWith('/api/query') && r.method() === 'POST') groundBodies.push(r.postData()); };
  page.on('request', onRequest);
  await page.click('#tool-ground');
  await draw([[300, 500], [400, 501], [500, 502]]);
  page.off('request', onRequest);
  const sentGround = groundBodies.map((b) => JSON.parse(b).poses[0].ground).filter(Boolean);
  check(sentGround.length > 0 && sentGround[0].length === 2, 'the ground line is sent with the pose, as its two ends');
  check((await listed())[0] === 'walk', 'the walk is still the best match on its ground line');
  await page.click('#tool-pose');
  if (features.multi_pose === 'combined') {
    await page.click('#add-pose');
    for (const stroke of strokes) await draw(stroke.points);
    check((await page.textContent('#query-status')).includes('2 key poses'), 'a second key pose joins the query');
    check((await listed()).includes('walk'), 'the walk clip is listed for two key poses');
  }
  check(pageErrors.length === 0, `no errors in the page${pageErrors.length ? ': ' + pageErrors.join('; ') : ''}`);

  await context.close();
  context = null;
  server.kill('SIGINT');
  const code = await new Promise((ok) => (server.exitCode !== null ? ok(server.exitCode) : server.on('exit', ok)));
  check(code === 0, 'the server stops on SIGINT with exit code 0');
  const requests = server.log().split('\n').filter((l) => /^(GET|POST) /.test(l));
  check(requests.some((l) => /^POST \/api\/blend 200 /.test(l)), `the server logged ${requests.length} requests`);
}

let failed = false;
try {
  await main();
  log('PASSED');
} catch (e) {
  failed = true;
  console.error('FAIL:', e.stack || e.message);
}
clearTimeout(watchdog);
await cleanup();
process.exit(failed ? 1 : 0);
