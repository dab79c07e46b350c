// End-to-end test of the sketch pad: `sketch2mocap serve` on the sample database, driven
// in Debian's headless Chromium through playwright-core. It draws the strokes of
// data/sketches/walk.json with the mouse, waits for the matches after every stroke,
// checks that the walk clip is listed, plays it (left limbs blue, right red), marks
// ranges with In and Out, adds two to the timeline, blends them and checks the
// downloaded BVH is as long as the timeline. Then, as an animator uses the pad: the
// strokes drawn in any order take the parts the server read; refused strokes are named
// in the user's words, and the guided order warns alike rather than searching; a
// scribble of more points than the server takes is simplified and matched.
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
  const pageErrors = [], refused = [];
  page.on('pageerror', (e) => pageErrors.push(e.message));
  // A 400 the test asks for (a stroke the server cannot place) is Chromium's console error
  // too; it is counted apart.
  page.on('console', (m) => {
    const asked = /^Failed to load resource: the server responded with a status of 400/.test(m.text());
    if (m.type() === 'error' && !asked) pageErrors.push(m.text());
  });
  page.on('response', (r) => { if (r.status() === 400) refused.push(new URL(r.url()).pathname); });

  await page.goto(server.url);
  await page.waitForSelector('body[data-ready="1"]', { timeout: 20000 });
  check((await page.textContent('#db-summary')).includes('8 clips'), 'the page shows the sample database (8 clips)');

  // Draw data/sketches/walk.json stroke by stroke, in canvas units mapped onto the page.
  const sketch = JSON.parse(readFileSync(join(root, 'data', 'sketches', 'walk.json'), 'utf8'));
  const box = await page.locator('#sketch').boundingBox();
  const toPage = ([x, y]) => [box.x + (x * box.width) / sketch.width, box.y + (y * box.height) / sketch.height];
  const listed = () => page.$$eval('#results .result', (els) => els.map((e) => e.dataset.clip));
  // An action (a stroke, Undo, a mode), then the page's answer to it: the server's, or the
  // page's own warning.
  const answered = async (action) => {
    const before = Number((await page.getAttribute('body', 'data-answered')) || 0);
    await action();
    await page.waitForFunction((n) => Number(document.body.dataset.answered || 0) > n && document.body.dataset.busy === '0',
      before, { timeout: 30000 });
  };
  // One stroke with the mouse (page pixels), then the answer to the query it sends.
  const drawPage = (pts, { perPoint = 3 } = {}) => answered(async () => {
    await page.mouse.move(...pts[0]);
    await page.mouse.down();
    for (let i = 1; i < pts.length; ++i) {
      // Several mouse events per point, as a hand makes them.
      const [x0, y0] = pts[i - 1], [x1, y1] = pts[i];
      for (let k = 1; k <= perPoint; ++k)
        await page.mouse.move(x0 + ((x1 - x0) * k) / perPoint, y0 + ((y1 - y0) * k) / perPoint);
    }
    await page.mouse.up();
  });
  const draw = (points) => drawPage(points.map(toPage));
  // The POST /api/query bodies the page sends while `action` runs.
  const queriesDuring = async (action) => {
    const bodies = [];
    const onRequest = (r) => { if (r.url().endsWith('/api/query') && r.method() === 'POST') bodies.push(JSON.parse(r.postData())); };
    page.on('request', onRequest);
    try { await action(); } finally { page.off('request', onRequest); }
    return bodies;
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
  const results = lastQuery && lastQuery.poses ? lastQuery.poses[0].results : [];
  check(results.length === cards.length && results.every((r, i) => r.clip === cards[i].clip &&
    r.promoted === cards[i].promoted && typeof r.error_estimate_deg === 'number'),
  `the cards mark the results variety promoted (${results.filter((r) => r.promoted).map((r) => r.clip).join(', ') || 'none'})`);
  // Mixed first matches (two or more actions among the first four variety did not
  // promote): the page suggests a second key pose, and only then.
  const unpromoted = [...new Set(results.filter((r) => !r.promoted).slice(0, 4).map((r) => r.action).filter(Boolean))];
  const hintShown = await page.isVisible('#key-pose-hint');
  const hintText = hintShown ? await page.textContent('#key-pose-hint') : '';
  check(hintShown === (unpromoted.length >= 2) &&
    (!hintShown || (hintText.includes('+ key pose') && unpromoted.every((a) => hintText.includes(a)))) &&
    (await page.$eval('#add-pose', (b) => b.classList.contains('suggest'))) === hintShown,
  `the "+ key pose" hint is shown exactly when the first matches are mixed (${unpromoted.join(', ') || 'one action'}: ${hintShown ? 'shown' : 'not shown'})`);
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
  const marked = async () => [Number(await page.inputValue('#range-start')), Number(await page.inputValue('#range-end'))];
  // The scrubber at a frame (it pauses the player), as a hand drags it.
  const scrub = (frame) => page.evaluate((f) => {
    const sc = document.getElementById('scrubber');
    sc.value = String(f);
    sc.dispatchEvent(new Event('input'));
  }, frame);
  const fps = 30;  // /api/clip's frames, the page's timeline and blend
  // In past the range's end, then Out: In-Out, not the old end to Out.
  await setRange(0.2, 0.7);
  await scrub(30);
  await page.click('#mark-in');
  await scrub(60);
  await page.click('#mark-out');
  let range = await marked();
  check(range[0] === 1 && range[1] === 2,
    `In at 1.00 s then Out at 2.00 s marks 1.00-2.00 s, past the range there (0.20-0.70), found ${range.join('-')}`);
  // Out before the range's start, then In: In-Out again.
  await setRange(1.5, 2.0);
  await scrub(18);
  await page.click('#mark-out');
  await scrub(9);
  await page.click('#mark-in');
  range = await marked();
  check(range[0] === 0.3 && range[1] === 0.6,
    `Out at 0.60 s then In at 0.30 s marks 0.30-0.60 s, before the range there (1.50-2.00), found ${range.join('-')}`);

  // The player draws the left limbs blue, the right limbs red, the middle grey: the colour
  // at the middle of each bone that no other bone or joint comes near.
  const SIDE = { left: [45, 120, 205], right: [215, 70, 50], middle: [100, 95, 95] };
  const playerSides = () => page.evaluate(() => {
    const fig = player.figure, ctx = document.getElementById('player').getContext('2d');
    const dpr = window.devicePixelRatio || 1;
    if (!fig) return [];
    const bones = [];
    for (let j = 1; j < fig.length; ++j)
      if (PARENTS[j] >= 0 && fig[j] && fig[PARENTS[j]] && j !== HEAD) bones.push([fig[PARENTS[j]], fig[j], j]);
    const segDist = (q, a, b) => {
      const ex = b[0] - a[0], ey = b[1] - a[1], l2 = ex * ex + ey * ey;
      const t = l2 > 0 ? Math.max(0, Math.min(1, ((q[0] - a[0]) * ex + (q[1] - a[1]) * ey) / l2)) : 0;
      return Math.hypot(q[0] - a[0] - t * ex, q[1] - a[1] - t * ey);
    };
    const c = [(fig[HEAD][0] + fig[UPPER_NECK][0]) / 2, (fig[HEAD][1] + fig[UPPER_NECK][1]) / 2];
    const r = Math.hypot(fig[HEAD][0] - fig[UPPER_NECK][0], fig[HEAD][1] - fig[UPPER_NECK][1]) / 2;
    return bones.filter(([a, b]) => Math.hypot(b[0] - a[0], b[1] - a[1]) >= 14).flatMap(([a, b, j]) => {
      const m = [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2];
      const crossed = bones.some(([u, v, k]) => k !== j && segDist(m, u, v) < 7);
      if (crossed || Math.abs(Math.hypot(m[0] - c[0], m[1] - c[1]) - r) < 7) return [];
      const px = ctx.getImageData(Math.floor(m[0] * dpr), Math.floor(m[1] * dpr), 1, 1).data;
      return [{ joint: JOINT_NAMES[j], rgb: [px[0], px[1], px[2]] }];
    });
  });
  // Over a few frames, the player paused on each.
  const checkSides = async (what) => {
    const bones = [];
    for (const f of [0, 10, 20, 30]) {
      await scrub(f);
      bones.push(...(await playerSides()));
    }
    const side = (n) => (n.startsWith('left_') ? 'left' : n.startsWith('right_') ? 'right' : 'middle');
    const wrong = bones.filter((b) => !SIDE[side(b.joint)].every((v, k) => Math.abs(v - b.rgb[k]) <= 30));
    const counts = ['left', 'right', 'middle'].map((s) => bones.filter((b) => side(b.joint) === s).length);
    check(counts[0] > 0 && counts[1] > 0 && counts[2] > 0 && wrong.length === 0,
      `${what}: left limbs blue, right limbs red, the middle grey (${counts.join('/')} bones seen left/right/middle` +
      `${wrong.length ? '; wrong: ' + wrong.map((b) => `${b.joint} rgb(${b.rgb})`).join(', ') : ''})`);
  };
  await checkSides('the walk in the player');

  await setRange(0.2, 1.0);
  await page.click('#add-range');
  // A second range: the second match, marked In at frame 15 and Out at frame 46 (0.50 and
  // 1.533 s): the timeline, kept in milliseconds, ends 1.433 s on, a hair before frame 43.
  const second = clips.find((c) => c !== 'walk');
  await page.click(`#results .result[data-clip="${second}"]`);
  await page.waitForFunction((c) => document.body.dataset.clip === c, second, { timeout: 20000 });
  await scrub(15);
  await page.click('#mark-in');
  await scrub(46);
  await page.click('#mark-out');
  range = await marked();
  check(range[0] === 0.5 && range[1] === 1.53, `the second range is marked 0.50-1.53 s (${range.join('-')})`);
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
  const want = Math.round(end * fps) + 1;
  check(frames === want, `the BVH has ${want} frames (${end.toFixed(2)} s at 30 fps), found ${frames}`);
  // As long as the timeline says: the timeline's seconds, the blend's, and the file's.
  const timelineSays = /, ([\d.]+) s ·/.exec(await page.textContent('#timeline-status'))?.[1];
  const blendSays = /, ([\d.]+) s$/.exec(await page.textContent('#blend-status'))?.[1];
  check(timelineSays === end.toFixed(2) && blendSays === timelineSays && ((frames - 1) / fps).toFixed(2) === timelineSays,
    `the blend is as long as the timeline: ${timelineSays} s on the timeline, ${blendSays} s blended, ` +
    `${frames} frames (${((frames - 1) / fps).toFixed(2)} s) in the file`);
  await checkSides('the blend in the player');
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

  // ---- the sketch pad as an animator uses it -----------------------------------------
  // One key pose again, cleared, drawn in any order: spine, a leg, the head, ...
  if ((await page.$$('#pose-tabs button')).length > 2) {
    await answered(() => page.click('#pose-tabs button:text-is("×")'));
  }
  await page.click('#clear');
  await page.check('#free-order');
  const COLOR = { spine: [55, 65, 81], head: [124, 58, 237], arm: [37, 99, 235], leg: [5, 150, 105], unread: [168, 162, 158] };
  const kindOf = (part) => String(part).replace(/^(left|right)_/, '');
  // The parts the server read the strokes as: the page's last answer's "strokes".
  const readParts = () => page.evaluate(() => ((pose().answer && pose().answer.strokes) || []).map((r) => r.part));
  // The colour the sketch shows on each stroke: at the stroke's point farthest from every
  // other stroke, joint dot and part label.
  const strokeColors = () => page.evaluate(() => {
    const ctx = document.getElementById('sketch').getContext('2d'), dpr = window.devicePixelRatio || 1;
    const drawn = strokesOf(pose()), joints = Object.values((pose().answer && pose().answer.sketch) || {});
    const labels = drawn.map((s) => s.points[Math.floor(s.points.length / 2)]);
    return drawn.map((s, i) => {
      let best = null, room = -1;
      for (let k = Math.floor(s.points.length * 0.15); k < Math.ceil(s.points.length * 0.85); ++k) {
        const q = s.points[k];
        const d = Math.min(
          ...joints.map((j) => Math.hypot(j[0] - q[0], j[1] - q[1])),
          ...drawn.filter((o) => o !== s).flatMap((o) => o.points.map((r) => Math.hypot(r[0] - q[0], r[1] - q[1]))),
          ...labels.map(([x, y]) => (q[0] > x && q[0] < x + 90 && q[1] > y - 24 && q[1] < y ? 0 : Infinity)));
        if (d > room) { room = d; best = q; }
      }
      const px = ctx.getImageData(Math.floor(best[0] * dpr), Math.floor(best[1] * dpr), 1, 1).data;
      return { rgb: [px[0], px[1], px[2]], room, part: s.unread ? null : s.part };
    });
  });
  const near = (rgb, want) => want.every((v, k) => Math.abs(v - rgb[k]) <= 24);
  const hint = () => page.textContent('#hint');
  const emptyText = () => page.textContent('#results-empty');
  const walkStroke = (part, n = 0) => strokes.filter((st) => st.part === part)[n].points;
  const shifted = (pts, dx, dy) => pts.map(([x, y]) => [x + dx, y + dy]);
  await draw(walkStroke('spine'));
  await draw(walkStroke('leg', 0));
  let read = await readParts();
  let colors = await strokeColors();
  log('any order, spine and a leg read as', read.join(', '), JSON.stringify(colors));
  check(kindOf(read[1]) === 'leg' && near(colors[1].rgb, COLOR.leg) && !near(colors[1].rgb, COLOR.head),
    `any order: the 2nd stroke, read as a leg (${read[1]}), is drawn in the leg's colour, not the guided order's head colour (rgb ${colors[1].rgb})`);
  check(/\bhead\b/.test(await hint()) && await page.isVisible('#parts li.done:nth-child(5)') &&
    !(await page.isVisible('#parts li.done:nth-child(2)')),
    `any order: the parts list marks the leg read and the hint asks for the head, the first part not read ("${await hint()}")`);
  await draw(walkStroke('head'));
  // A second closed loop: refused by the server, and said in the user's words.
  await draw(shifted(walkStroke('head'), 90, 10));
  let said = await emptyText();
  colors = await strokeColors();
  log('a second loop:', said);
  check(/^The 4th stroke is a second closed loop; only the head is drawn closed \(the 3rd stroke is the head\)/.test(said) &&
    !/strokes\[|poses\[/.test(said), `a second closed loop is named as the user drew it: "${said}"`);
  check(near(colors[3].rgb, COLOR.unread) && !near(colors[3].rgb, COLOR.arm),
    `the refused stroke is not drawn as the guided order's arm (rgb ${colors[3].rgb})`);
  await answered(() => page.click('#undo'));
  await draw(walkStroke('arm', 0));
  await draw(walkStroke('leg', 1));
  await draw(walkStroke('arm', 1));
  read = await readParts();
  colors = await strokeColors();
  log('any order, all six read as', read.join(', '));
  check(read.map(kindOf).join() === 'spine,leg,head,arm,leg,arm',
    `any order: the server reads the strokes as drawn (${read.join(', ')})`);
  check(colors.every((c, i) => c.part === read[i] && near(c.rgb, COLOR[kindOf(read[i])])),
    `any order: every stroke takes the colour of the part read (${colors.map((c) => `rgb(${c.rgb})`).join(', ')})`);
  check((await hint()).includes('complete'), 'any order: the hint says the figure is complete');

  // Back to the guided order: each stroke keeps the part it was read as.
  const guidedBodies = await queriesDuring(() => answered(() => page.uncheck('#free-order')));
  const sentParts = guidedBodies.at(-1).poses[0].strokes.map((st) => st.part);
  check(sentParts.join() === 'spine,head,left_arm,right_arm,left_leg,right_leg' && (await listed()).length > 0,
    `the guided order keeps the parts read (${sentParts.join(', ')}) and matches`);
  // A leg 300 units off: warned in the same words, and not searched with.
  await answered(() => page.click('#undo'));  // the last arm
  await answered(() => page.click('#undo'));  // the last leg
  await page.click('#parts li:not(.done):nth-child(n+5)');  // draw the leg next
  let bodies = await queriesDuring(() => draw(shifted(walkStroke('leg', 1), 300, 0)));
  said = await emptyText();
  log('a leg 300 units off:', said);
  check(bodies.length === 0 && (await listed()).length === 0 &&
    /^The 5th stroke \(leg\) cannot be placed: it comes no nearer than \d+ canvas units to the ends of the spine/.test(said), `guided: a leg 300 units off is not searched with, and said: "${said}"`);
  await answered(() => page.click('#undo'));
  check((await listed()).length > 0, 'guided: after Undo it matches again');
  // A second head, drawn as an arm.
  bodies = await queriesDuring(() => draw(shifted(walkStroke('head'), 60, 60)));
  said = await emptyText();
  log('a second head in the guided order:', said);
  check(bodies.length === 0 &&
    /^The 5th stroke \(arm\) is a second closed loop; only the head is drawn closed \(the 3rd stroke is the head\)/.test(said),
    `guided: a second head is not searched with, and said: "${said}"`);
  await answered(() => page.click('#undo'));

  // A scribble of more points than the server takes (5,000 a stroke): an arm drawn as a
  // coil, 8 units round, 230 turns from the shoulder out. The page sends it simplified (RDP:
  // every drawn point within a quarter unit of the line sent), and it is matched. Its
  // pointer events are dispatched in the page: the mouse's come a frame apart.
  const limit = (await page.evaluate(() => fetch('/api/database').then((r) => r.json()))).limits.stroke_points;
  const [sx, sy] = walkStroke('arm', 1)[0], [hx, hy] = walkStroke('arm', 1).at(-1), turns = 230, coil = [];
  for (let t = 0; t <= 2 * Math.PI * turns; t += 0.002) {
    const a = t / (2 * Math.PI * turns);
    const q = [sx + a * (hx - sx) + 8 * Math.sin(t), sy + a * (hy - sy) + 8 - 8 * Math.cos(t)];
    if (!coil.length || Math.hypot(q[0] - coil.at(-1)[0], q[1] - coil.at(-1)[1]) >= 2.05) coil.push(q);
  }
  const started = Date.now();
  bodies = await queriesDuring(() => answered(async () => {
    const pts = coil.map(toPage);
    await page.mouse.move(...pts[0]);
    await page.mouse.down();
    await page.evaluate((moves) => {
      const canvas = document.getElementById('sketch');
      for (const [clientX, clientY] of moves)
        canvas.dispatchEvent(new PointerEvent('pointermove',
          { clientX, clientY, pointerId: 1, pointerType: 'mouse', buttons: 1, bubbles: true }));
    }, pts.slice(1, -1));
    await page.mouse.move(...pts.at(-1));
    await page.mouse.up();
  }));
  const drawnPoints = await page.evaluate(() => strokesOf(pose()).at(-1).points);
  const sentStroke = bodies.at(-1).poses[0].strokes.find((st) => st.points.length > 60);
  const segDist = (q, a, b) => {
    const ex = b[0] - a[0], ey = b[1] - a[1], l2 = ex * ex + ey * ey;
    const t = l2 > 0 ? Math.max(0, Math.min(1, ((q[0] - a[0]) * ex + (q[1] - a[1]) * ey) / l2)) : 0;
    return Math.hypot(q[0] - a[0] - t * ex, q[1] - a[1] - t * ey);
  };
  // The points sent are drawn points, in order (RDP keeps points); every drawn point
  // between two of them lies within the tolerance of the segment joining them.
  let worst = Infinity;
  if (sentStroke) {
    const kept = [];
    for (const q of sentStroke.points) {
      const from = kept.length ? kept.at(-1) + 1 : 0;
      const at = drawnPoints.findIndex((r, i) => i >= from && r[0] === q[0] && r[1] === q[1]);
      kept.push(at < 0 ? NaN : at);
    }
    worst = kept.some(Number.isNaN) || kept[0] !== 0 || kept.at(-1) !== drawnPoints.length - 1 ? Infinity : 0;
    for (let k = 0; k + 1 < kept.length && worst < Infinity; ++k)
      for (let i = kept[k] + 1; i < kept[k + 1]; ++i)
        worst = Math.max(worst, segDist(drawnPoints[i], drawnPoints[kept[k]], drawnPoints[kept[k + 1]]));
  }
  said = await emptyText();
  log(`scribble: ${coil.length} pointer events in ${Date.now() - started} ms, ${drawnPoints.length} points drawn, ` +
    `${sentStroke ? sentStroke.points.length : 'no stroke of them'} sent, worst ${worst.toFixed(3)}`);
  check(drawnPoints.length > limit && sentStroke && sentStroke.points.length <= limit && worst <= 0.25 + 1e-9,
    `a stroke of ${drawnPoints.length} points (over the server's ${limit}) is sent as ${sentStroke ? sentStroke.points.length : 'none'}, every drawn point within ${worst.toFixed(3)} units of it`);
  check((await listed()).length > 0 && !(await page.isVisible('#results-empty')),
    `the simplified scribble is matched, not refused${(await page.isVisible('#results-empty')) ? ` ("${said}")` : ''}`);
  // Where simplifying cannot get there (a turn every point), evenly spaced points of it:
  // within the limit a stroke, and all strokes within the limit in all.
  const fit = await page.evaluate(() => {
    if (typeof simplifyToLimits !== 'function') return { one: NaN, five: [], limits: {} };
    const zigzag = (n) => Array.from({ length: n }, (_, i) => [i * 0.05, i % 2 ? 5 : 0]);
    const one = simplifyToLimits([zigzag(12000)])[0];
    const five = simplifyToLimits([1, 2, 3, 4, 5].map(() => zigzag(4800)));
    return { one: one.length, ends: one[0][0] === 0 && one.at(-1)[0] === 11999 * 0.05,
      five: five.map((l) => l.length), limits: LIMITS };
  });
  check(fit.one <= fit.limits.stroke_points && fit.one > fit.limits.stroke_points * 0.9 && fit.ends &&
    fit.five.reduce((a, n) => a + n, 0) <= fit.limits.points && fit.five.every((n) => n > 3000),
  `a zigzag of 12,000 points is cut to ${fit.one} (its ends kept); five of 4,800 to ${fit.five.join(', ')} (at most ${fit.limits.points} in all)`);
  await answered(() => page.click('#undo'));

  check(pageErrors.length === 0, `no errors in the page${pageErrors.length ? ': ' + pageErrors.join('; ') : ''}`);
  check(refused.length === 1 && refused[0] === '/api/query', `one request refused, the second loop's (${refused.join(', ') || 'none'})`);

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
