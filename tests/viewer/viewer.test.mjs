// The viewer end to end: the real service, the real page in headless Chromium (Debian's
// `chromium`, driven by playwright-core). Run by `tests/viewer/run.sh`, which builds the binary
// and installs what is missing. Screenshots go to tests/viewer/output/.
//
// Environment: SPLINETRACK_BIN (the binary; default ../../target/debug/splinetrack),
// CHROMIUM (default /usr/bin/chromium).

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { mkdirSync, readFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const here = dirname(fileURLToPath(import.meta.url));
const repo = join(here, '..', '..');
const output = join(here, 'output');
mkdirSync(output, { recursive: true });

/** The viewer's number format (its `fmt`): 6 significant digits. */
const fmt = (v) => (v === 0 ? '0' : Number(v.toPrecision(6)).toString());

let server;
let base;
let browser;

/** Starts the service on a free port and resolves with its address once it listens. */
function startServer() {
  const bin = process.env.SPLINETRACK_BIN || join(repo, 'target', 'debug', 'splinetrack');
  return new Promise((resolve, reject) => {
    const child = spawn(bin, ['serve', '--addr', '127.0.0.1:0'], { stdio: ['ignore', 'pipe', 'pipe'] });
    let seen = '';
    const timer = setTimeout(() => reject(new Error(`the service did not start:\n${seen}`)), 20000);
    const look = (chunk) => {
      seen += chunk.toString();
      const m = seen.match(/listening addr=(127\.0\.0\.1:\d+)/);
      if (m) {
        clearTimeout(timer);
        resolve({ child, addr: `http://${m[1]}` });
      }
    };
    child.stdout.on('data', look);
    child.stderr.on('data', look);
    child.on('exit', (code) => reject(new Error(`the service exited with ${code}:\n${seen}`)));
  });
}

before(async () => {
  const s = await startServer();
  server = s.child;
  base = s.addr;
  browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    args: [
      '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync',
    ],
  });
});

after(async () => {
  if (browser) await browser.close();
  if (server) server.kill('SIGTERM');
});

async function newPage() {
  const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  const problems = [];
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  page.on('console', (m) => m.type() === 'error' && problems.push(`console: ${m.text()}`));
  page.on('requestfailed', (r) => problems.push(`request failed: ${r.url()}`));
  return { page, problems };
}

/** Client coordinates of the map point `p` (the viewer draws in map coordinates, y up). */
async function screenPoint(page, p) {
  return page.evaluate(([x, y]) => {
    const world = document.getElementById('world');
    const svg = document.getElementById('view');
    const pt = svg.createSVGPoint();
    pt.x = x;
    pt.y = y;
    const q = pt.matrixTransform(world.getScreenCTM());
    return { x: q.x, y: q.y };
  }, p);
}

const text = (page, key) => page.locator(`#summary dd[data-key="${key}"]`).textContent();

/**
 * Every route cell's fill is the page's own γ colour (`gammaColour` of viewer.js) of the API's γ
 * for that cell, between the least and largest γ of the certified cells; the fills, in order.
 */
async function assertGammaFills(page, report) {
  const certified = report.cells.filter((c) => c.status === 'certified').map((c) => c.gamma);
  const [lo, hi] = [Math.min(...certified), Math.max(...certified)];
  const expected = await page.evaluate(async ([cells, lo, hi]) => {
    const { gammaColour } = await import('/viewer/viewer.js');
    return cells.map((c) => (c.status === 'certified' ? gammaColour(c.gamma, lo, hi) : ''));
  }, [report.cells, lo, hi]);
  const fills = await page.$$eval('#route .route-cell', (ps) => ps.map((p) => [Number(p.dataset.cell), p.style.fill]));
  assert.equal(fills.length, report.cells.length);
  const norm = (c) => c.replace(/\s/g, '');
  for (const [i, fill] of fills) {
    assert.equal(norm(fill), norm(expected[i]), `cell ${i} (γ = ${report.cells[i].gamma}) is filled ${fill}, its colour is ${expected[i]}`);
  }
  return fills.map(([, f]) => norm(f));
}

test('the 20-pillar room: load, click start and goal, plan, roll out, scrub the time', async () => {
  const { page, problems } = await newPage();
  await page.goto(`${base}/viewer`);
  const nav = await page.evaluate(() => performance.getEntriesByType('navigation')[0].toJSON());
  console.log(`viewer: page loaded in ${nav.loadEventEnd.toFixed(1)} ms (DOMContentLoaded ${nav.domContentLoadedEventEnd.toFixed(1)} ms)`);

  // the example map, decomposed by the service
  const decomposed = page.waitForResponse((r) => r.url().endsWith('/v1/decompose'));
  await page.selectOption('#example', 'map-room-20-pillars');
  const decomposition = await (await decomposed).json();
  await page.waitForFunction((n) => document.querySelectorAll('#cells .cell').length === n, decomposition.cells.length);

  // start and goal by clicking the map: those of examples/plan-room-20-pillars.json
  const request = JSON.parse(readFileSync(join(repo, 'examples', 'plan-room-20-pillars.json'), 'utf8'));
  const start = await screenPoint(page, request.start);
  await page.mouse.click(start.x, start.y);
  await page.waitForSelector('#start-marker');
  const planned = page.waitForResponse((r) => r.url().endsWith('/v1/plan'));
  const goal = await screenPoint(page, request.goal);
  await page.mouse.click(goal.x, goal.y);
  const planResponse = await planned;
  assert.equal(planResponse.status(), 200);
  const plan = await planResponse.json();
  const sent = JSON.parse(planResponse.request().postData());
  for (const k of [0, 1]) {
    assert.ok(Math.abs(sent.start[k] - request.start[k]) < 0.05, `start ${sent.start} for ${request.start}`);
    assert.ok(Math.abs(sent.goal[k] - request.goal[k]) < 0.05, `goal ${sent.goal} for ${request.goal}`);
  }
  assert.equal(plan.result.status, 'certified');

  // what is drawn and shown is what the API answered
  await page.waitForFunction((n) => document.querySelectorAll('#route .route-cell').length === n, plan.scenario.cells.length);
  assert.equal(await page.locator('#reference').count(), 1);
  const d = await page.locator('#reference').getAttribute('d');
  assert.ok(d.split('L').length > 40 * plan.scenario.segments.length, 'the reference is drawn along every segment');
  assert.equal(await text(page, 'status'), plan.result.status);
  assert.equal(await text(page, 'cells'), String(plan.result.cells.length));
  assert.equal(await text(page, 'route'), plan.route.join(' → '));
  const gammas = plan.result.cells.map((c) => c.gamma);
  assert.equal(await text(page, 'min-gamma'), fmt(Math.min(...gammas)));
  const duration = plan.scenario.segments.reduce((t, s) => t + s.duration, 0);
  assert.equal(await text(page, 'duration'), fmt(duration));
  // each cell's colour and panel: hover cell 1
  const cell = page.locator('#route .route-cell[data-cell="1"]');
  await cell.hover();
  await page.waitForFunction(() => document.getElementById('cell-info').dataset.cell === '1');
  const info = await page.locator('#cell-info').textContent();
  assert.ok(info.includes(fmt(plan.result.cells[1].gamma)), `${info} shows γ = ${fmt(plan.result.cells[1].gamma)}`);
  assert.ok(info.includes(plan.result.cells[1].binding.join(', ') || 'none'), info);
  await assertGammaFills(page, plan.result);
  await page.screenshot({ path: join(output, 'plan.png') });

  // a rollout of 100 agents
  await page.fill('#agents', '100');
  const rolled = page.waitForResponse((r) => r.url().includes('/rollouts'));
  await page.click('#rollout');
  const rolledRes = await rolled;
  // a cell certificate covers every start in the shrunk cells: the default region, none sent
  assert.equal(JSON.parse(rolledRes.request().postData()).random_agents.region, undefined);
  const rollout = await rolledRes.json();
  await page.waitForFunction(() => window.splinetrackViewer.positions.length === 100);
  assert.equal(await page.locator('#lookahead-note').count(), 0, 'a point robot needs no note');
  assert.equal(await text(page, 'agents'), String(rollout.summary.agents));
  assert.equal(await text(page, 'arrived'), String(rollout.summary.arrived));
  assert.equal(await text(page, 'collisions'), String(rollout.summary.collisions));
  assert.equal(await text(page, 'min-clearance'), fmt(rollout.summary.min_clearance));
  assert.equal(await page.locator('#plot-error').count(), 1);
  assert.equal(await page.locator('#plot-clearance').count(), 1);

  // the time slider moves the agents to where their paths say
  const end = Math.max(...rollout.agents.map((a) => a.path[a.path.length - 1][0]));
  const sample = rollout.agents[0].path[Math.floor(rollout.agents[0].path.length / 2)];
  await page.$eval('#time', (el, t) => {
    el.value = String(t);
    el.dispatchEvent(new Event('input', { bubbles: true }));
  }, sample[0]);
  const at = await page.evaluate(() => window.splinetrackViewer.positions[0]);
  assert.ok(Math.abs(at[0] - sample[1]) < 1e-6 && Math.abs(at[1] - sample[2]) < 1e-6, `agent 0 at ${at}, its path says ${sample}`);
  assert.equal(await page.locator('#time-value').textContent(), `${sample[0].toFixed(2)} s`);
  await page.screenshot({ path: join(output, 'rollout.png') });

  // play: the animation's frame rate with 100 agents (reported, not asserted: a timing)
  await page.$eval('#time', (el) => {
    el.value = '0';
    el.dispatchEvent(new Event('input', { bubbles: true }));
  });
  const frames0 = await page.evaluate(() => window.splinetrackViewer.frames);
  await page.click('#play');
  await page.waitForTimeout(2000);
  const frames1 = await page.evaluate(() => window.splinetrackViewer.frames);
  await page.click('#play');
  const t = await page.evaluate(() => window.splinetrackViewer.time);
  assert.ok(t > 1 && t < end, `the animation ran (t = ${t})`);
  console.log(`viewer: ${((frames1 - frames0) / 2).toFixed(1)} frames per second with 100 agents over 2 s`);
  await page.screenshot({ path: join(output, 'playing.png') });

  // the link reopens the view: same example, start, goal and answer
  await page.click('#link');
  const url = page.url();
  assert.ok(url.includes('#'), url);
  const again = await newPage();
  const replanned = again.page.waitForResponse((r) => r.url().endsWith('/v1/plan'));
  await again.page.goto(url);
  const plan2 = await (await replanned).json();
  assert.equal(plan2.result.id, plan.result.id, 'the link plans the same scenario');
  await again.page.close();

  // unicycles without wheel limits: none sent, no saturation counted
  await page.fill('#agents', '10');
  await page.selectOption('#model', 'unicycle');
  let rolledOut = page.waitForResponse((r) => r.url().includes('/rollouts'));
  await page.click('#rollout');
  let res = await rolledOut;
  assert.deepEqual(Object.keys(JSON.parse(res.request().postData()).model).sort(), ['kind', 'lookahead']);
  const free = await res.json();
  assert.ok(free.agents.every((a) => a.saturated_steps === undefined), 'no limits, no count');
  await page.waitForFunction(() => window.splinetrackViewer.positions.length === 10);
  // beside "certified": what the certificate covers for a unicycle (its look-ahead point), and
  // how much closer its body may come (ℓ; here clearance 0.1 < ℓ 0.2, so even the axle may touch)
  const note = page.locator('#lookahead-note');
  assert.ok(await note.isVisible(), 'the note is shown');
  assert.equal(await page.evaluate(() => document.getElementById('lookahead-note').previousElementSibling.dataset.key), 'status');
  const said = await note.textContent();
  const c = plan.scenario.parameters.clearance;
  for (const words of ['look-ahead point', 'ℓ = 0.2 m', `clearance ${fmt(c)} m`, 'closer to a wall', `c − ℓ = ${fmt(c - 0.2)} m`]) {
    assert.ok(said.includes(words), `${said} says ${words}`);
  }
  assert.ok((await page.locator('#plots').textContent()).includes('of the look-ahead point'));
  assert.equal(await page.locator('#summary dd[data-key="saturated"]').count(), 0);
  // a tight speed limit (0.3 m/s for a route planned at 1 m/s): the saturated agents are marked
  await page.fill('#wheel-speed', '0.3');
  await page.fill('#turn-rate', '');
  rolledOut = page.waitForResponse((r) => r.url().includes('/rollouts'));
  await page.click('#rollout');
  res = await rolledOut;
  const model = JSON.parse(res.request().postData()).model;
  assert.deepEqual(model, { kind: 'unicycle', lookahead: 0.2, max_speed: 0.3 });
  const limited = await res.json();
  assert.equal(res.status(), 200, JSON.stringify(limited).slice(0, 300));
  const saturated = limited.agents.filter((a) => a.saturated_steps > 0);
  assert.ok(saturated.length > 0, 'a 0.3 m/s limit saturates the wheels');
  await page.waitForSelector('#summary dd[data-key="saturated"]');
  assert.equal(await text(page, 'saturated'), String(saturated.length));
  const options = await page.$$eval('#agent-select option', (os) => os.map((o) => o.textContent));
  limited.agents.forEach((a, i) => {
    const marked = options[i].includes(`(saturated ${a.saturated_steps} steps)`);
    assert.equal(marked, a.saturated_steps > 0, `agent ${i}: ${options[i]}, ${a.saturated_steps} saturated steps`);
  });
  await page.screenshot({ path: join(output, 'saturated.png') });

  // a refused rollout (over the service's 1000 agents) clears the picture and the numbers, and
  // shows the problem: nothing of the answers before is left to be read as this one's
  await page.fill('#agents', '5000');
  rolledOut = page.waitForResponse((r) => r.url().includes('/rollouts'));
  await page.click('#rollout');
  res = await rolledOut;
  assert.equal(res.status(), 413);
  const tooMany = await res.json();
  await page.waitForSelector('#error:not([hidden])');
  assert.ok((await page.locator('#error').textContent()).includes(tooMany.detail));
  assert.equal(await page.locator('#route .route-cell').count(), 0, 'the route is gone');
  assert.equal(await page.locator('#cells .cell').count(), 0, 'the cells are gone');
  assert.equal(await page.locator('#summary dd').count(), 0, 'the numbers are gone');
  assert.equal(await page.locator('#plots canvas').count(), 0, 'the plots are gone');
  assert.deepEqual(await page.evaluate(() => [window.splinetrackViewer.rollout, window.splinetrackViewer.positions.length]), [null, 0]);
  assert.ok(await page.locator('#world .free').first().isVisible(), 'the map stays');

  // a click inside a route cell places a new start (the cell's details come from hover and focus)
  const corner = plan.scenario.cells[1].vertices;
  const inside = [0, 1].map((k) => corner.reduce((t, v) => t + v[k], 0) / corner.length);
  const click = await screenPoint(page, inside);
  await page.mouse.click(click.x, click.y);
  await page.waitForFunction(() => window.splinetrackViewer.goal === null && window.splinetrackViewer.plan === null);
  const placed = await page.evaluate(() => window.splinetrackViewer.start);
  assert.ok(Math.hypot(placed[0] - inside[0], placed[1] - inside[1]) < 0.05, `start ${placed} for ${inside}`);

  assert.deepEqual(problems.filter((p) => !p.includes('413')), []);
  await page.close();
});

test('an invalid map shows the API error beside the part of the document it points at', async () => {
  const { page, problems } = await newPage();
  await page.goto(`${base}/viewer`);
  // a boundary that crosses itself (a bow tie)
  const doc = { map: { boundary: [[0, 0], [10, 5], [10, 0], [0, 5]], holes: [] } };
  await page.fill('#document', JSON.stringify(doc));
  const refused = page.waitForResponse((r) => r.url().endsWith('/v1/decompose'));
  await page.click('#load');
  const res = await refused;
  assert.equal(res.status(), 422);
  const problem = await res.json();
  await page.waitForSelector('#error:not([hidden])');
  const shown = await page.locator('#error').textContent();
  assert.ok(shown.includes(problem.detail), shown);
  for (const e of problem.errors) {
    assert.ok(shown.includes(e.pointer) && shown.includes(e.code), `${shown} lists ${e.pointer}`);
  }
  // the pointed-at vertices are marked in the document echo
  const marks = await page.$$eval('#echo mark', (ms) => ms.map((m) => m.textContent));
  const pointed = problem.errors.map((e) => e.pointer.split('/').slice(1).reduce((v, k) => v[k], doc));
  assert.ok(marks.length >= 1, 'something is marked');
  for (const v of pointed) {
    assert.ok(marks.some((m) => m.replace(/\s/g, '').includes(JSON.stringify(v))), `${JSON.stringify(v)} is marked in ${marks}`);
  }
  await page.screenshot({ path: join(output, 'invalid-map.png') });
  // no answer at all (the connection fails): said so, as a refusal is
  await page.route('**/v1/decompose', (route) => route.abort('connectionreset'));
  await page.fill('#document', JSON.stringify({ map: { boundary: [[0, 0], [4, 0], [4, 2], [0, 2]] } }));
  await page.click('#load');
  await page.waitForFunction(() => document.getElementById('error').textContent.includes('did not answer POST /v1/decompose'));
  assert.equal(await page.locator('#echo mark').count(), 0, 'nothing is pointed at');
  assert.deepEqual(problems.filter((p) => !p.includes('422') && !p.includes('/v1/decompose') && !p.includes('ERR_CONNECTION_RESET')), []);
  await page.close();
});

test('by keyboard: typed start and goal, a tube certificate, and its tube drawn', async () => {
  const { page, problems } = await newPage();
  await page.goto(`${base}/viewer`);
  const request = JSON.parse(readFileSync(join(repo, 'examples', 'plan-corridor.json'), 'utf8'));
  const decomposed = page.waitForResponse((r) => r.url().endsWith('/v1/decompose'));
  await page.focus('#example');
  await page.selectOption('#example', 'map-corridor');
  await decomposed;
  for (const [id, v] of [['#start-x', request.start[0]], ['#start-y', request.start[1]], ['#goal-x', request.goal[0]], ['#goal-y', request.goal[1]]]) {
    await page.fill(id, String(v));
    await page.press(id, 'Tab');
  }
  await page.selectOption('#certificate', 'tube');
  await page.fill('#tube-radius', '0.15');
  // a speed limit makes the rates differ from cell to cell
  await page.fill('#max-speed', '1.5');
  const planned = page.waitForResponse((r) => r.url().endsWith('/v1/plan'));
  await page.focus('#plan');
  await page.keyboard.press('Enter');
  const res = await planned;
  const sent = JSON.parse(res.request().postData());
  assert.deepEqual([sent.start, sent.goal], [request.start, request.goal]);
  assert.equal(sent.parameters.certificate, 'tube');
  assert.equal(sent.parameters.tube_radius, 0.15);
  const plan = await res.json();
  assert.equal(res.status(), 200, JSON.stringify(plan));
  assert.equal(plan.scenario.parameters.tube_radius, 0.15);
  assert.equal(plan.result.status, 'certified');
  // the cells' rates differ, and so do their colours: each the page's colour of the API's γ
  await page.waitForFunction((n) => document.querySelectorAll('#route .route-cell').length === n, plan.scenario.cells.length);
  const fills = await assertGammaFills(page, plan.result);
  const rates = plan.result.cells.map((c) => c.gamma);
  assert.ok(Math.max(...rates) - Math.min(...rates) > 0.5, `the rates differ: ${rates}`);
  assert.ok(new Set(fills).size > 1, `the cells of different γ have different colours: ${fills}`);
  await page.waitForSelector('#tube');
  assert.equal(Number(await page.locator('#tube').getAttribute('stroke-width')), 0.3);
  // the route's cells are in the tab order and say their rate
  const label = await page.locator('#route .route-cell').first().getAttribute('aria-label');
  assert.ok(label.startsWith('cell 0: '), label);
  await page.screenshot({ path: join(output, 'tube.png') });
  // every field is labelled with the member of the API it sets
  const members = {
    clearance: 'clearance', speed: 'speed', 'max-speed': 'max_speed', certificate: 'certificate', 'tube-radius': 'tube_radius',
    disturbance: 'disturbance_bound', agents: 'random_agents.count', model: 'model.kind', lookahead: 'model.lookahead',
    'wheel-speed': 'model.max_speed', 'turn-rate': 'model.max_turn_rate', noise: 'noise.bound', seed: 'seed',
  };
  for (const [id, member] of Object.entries(members)) {
    const l = await page.locator(`label[for="${id}"]`).textContent();
    assert.ok(l.includes(member), `the label of #${id}, ${l}, names ${member}`);
  }
  assert.ok(!(await page.locator('#controls').textContent()).includes('Radius'), 'no "Radius": the API says clearance');
  assert.equal(sent.parameters.clearance, Number(await page.inputValue('#clearance')));
  // a tube certificate's agents start in the tube: all of them, as the answer counts
  await page.fill('#agents', '10');
  const rolled = page.waitForResponse((r) => r.url().includes('/rollouts'));
  await page.click('#rollout');
  const rolledRes = await rolled;
  assert.equal(JSON.parse(rolledRes.request().postData()).random_agents.region, 'tube');
  const rollout = await rolledRes.json();
  assert.equal(rolledRes.status(), 200, JSON.stringify(rollout).slice(0, 300));
  assert.equal(rollout.summary.started_in_tube, 10);
  await page.waitForSelector('#summary dd[data-key="started-in-tube"]');
  assert.equal(await text(page, 'started-in-tube'), '10');
  assert.equal(await text(page, 'tube-held'), String(rollout.summary.tube_held));
  assert.deepEqual(problems, []);
  await page.close();
});

test('a scenario is solved and drawn the same way', async () => {
  const { page, problems } = await newPage();
  await page.goto(`${base}/viewer`);
  const solved = page.waitForResponse((r) => r.url().endsWith('/v1/scenarios'));
  await page.selectOption('#example', 'figure-eight');
  const res = await solved;
  assert.equal(res.status(), 200);
  const report = await res.json();
  const scenario = JSON.parse(readFileSync(join(repo, 'examples', 'figure-eight.json'), 'utf8'));
  await page.waitForFunction((n) => document.querySelectorAll('#route .route-cell').length === n, scenario.cells.length);
  assert.equal(await text(page, 'status'), report.status);
  assert.equal(await text(page, 'min-gamma'), fmt(Math.min(...report.cells.map((c) => c.gamma))));
  // each cell's colour is the page's colour of the API's γ (here all at the gain cap: one colour)
  await assertGammaFills(page, report);
  await page.locator('#route .route-cell[data-cell="3"]').focus();
  await page.waitForFunction(() => document.getElementById('cell-info').dataset.cell === '3');
  assert.ok((await page.locator('#cell-info').textContent()).includes(fmt(report.cells[3].gamma)));
  assert.deepEqual(problems, []);
  await page.close();
});

test('an occupancy grid is drawn under its cells, and a route is planned on it', async () => {
  const { page, problems } = await newPage();
  await page.goto(`${base}/viewer`);
  const decomposed = page.waitForResponse((r) => r.url().endsWith('/v1/decompose'));
  await page.selectOption('#example', 'map-grid-corridor');
  const res = await decomposed;
  assert.equal(res.status(), 200);
  const decomposition = await res.json();
  await page.waitForFunction((n) => document.querySelectorAll('#cells .cell').length === n, decomposition.cells.length);
  await page.waitForSelector('#grid');
  // the picture spans the grid: its size in pixels times the resolution
  const doc = JSON.parse(readFileSync(join(repo, 'examples', 'map-grid-corridor.json'), 'utf8'));
  const grid = doc.map.occupancy_grid;
  const header = Buffer.from(grid.image, 'base64').toString('latin1').split(/\s+/);
  const [w, h] = [Number(header[1]), Number(header[2])];
  assert.equal(Number(await page.locator('#grid').getAttribute('width')), w * grid.resolution);
  assert.equal(Number(await page.locator('#grid').getAttribute('height')), h * grid.resolution);
  // every decomposed cell lies on the picture (to 2 px: the outlines' strokes are 1.5 px wide)
  const box = await page.locator('#grid').boundingBox();
  const cellsBox = await page.locator('#cells').boundingBox();
  const within = cellsBox.x >= box.x - 2 && cellsBox.y >= box.y - 2
    && cellsBox.x + cellsBox.width <= box.x + box.width + 2 && cellsBox.y + cellsBox.height <= box.y + box.height + 2;
  assert.ok(within, JSON.stringify([box, cellsBox]));
  // the mesh hidden: the grid stays, and stays so through a new picture
  await page.uncheck('#show-cells');
  assert.equal(await page.locator('#cells').isVisible(), false);
  assert.ok(await page.locator('#grid').isVisible());
  // a plan on it
  const planned = page.waitForResponse((r) => r.url().endsWith('/v1/plan'));
  for (const [id, v] of [['#start-x', 1], ['#start-y', 1], ['#goal-x', 9], ['#goal-y', 3]]) {
    await page.fill(id, String(v));
    await page.press(id, 'Tab');
  }
  await page.click('#plan');
  const plan = await (await planned).json();
  assert.equal(plan.result.status, 'certified', JSON.stringify(plan).slice(0, 300));
  await page.waitForFunction((n) => document.querySelectorAll('#route .route-cell').length === n, plan.scenario.cells.length);
  assert.equal(await page.locator('#cells .cell').count(), decomposition.cells.length);
  assert.equal(await page.locator('#cells').isVisible(), false, 'still hidden after the plan');
  assert.ok(await page.locator('#grid').isVisible());
  await page.screenshot({ path: join(output, 'grid.png') });
  await page.check('#show-cells');
  assert.ok(await page.locator('#cells').isVisible());
  assert.deepEqual(problems, []);
  await page.close();
});

/** A 60×40 PGM (P5) map at 0.1 m: free inside, a two-pixel unknown border (205) and a wall block
 * (0) in the middle; map_server's trinary reading. */
function wallPgm() {
  const [w, h] = [60, 40];
  const pixels = Buffer.alloc(w * h, 254);
  for (let y = 0; y < h; y++) {
    for (let x = 0; x < w; x++) {
      if (x < 2 || y < 2 || x >= w - 2 || y >= h - 2) pixels[y * w + x] = 205;
      else if (x >= 26 && x < 34 && y >= 12 && y < 28) pixels[y * w + x] = 0;
    }
  }
  return Buffer.concat([Buffer.from(`P5\n# a wall in a room\n${w} ${h}\n255\n`, 'latin1'), pixels]);
}

/** Its map.yaml, as map_server's map_saver writes one (a comment, the flat keys, the origin list). */
const wallYaml = (image = 'map.pgm', freeThresh = '0.196') => Buffer.from(
  `# map_server's fields\nimage: ${image}\nresolution: 0.1\norigin: [-3.0, -2.0, 0.0]\nnegate: 0\n`
  + `occupied_thresh: 0.65\nfree_thresh: ${freeThresh}\nmode: trinary\n`,
);

/** Chooses `files` ({name, buffer}) on the file input, as a person picking them together would. */
async function chooseFiles(page, files) {
  await page.setInputFiles('#file', files.map(({ name, buffer }) => ({
    name,
    buffer,
    mimeType: name.endsWith('.pgm') ? 'image/x-portable-graymap' : name.endsWith('.yaml') ? 'application/x-yaml' : 'application/octet-stream',
  })));
}

const statusSays = (page, words) => page.waitForFunction(
  (ws) => ws.every((w) => document.getElementById('status').textContent.includes(w)),
  words,
);

test('a ROS map.yaml with its PGM image loads as the occupancy grid it describes', async () => {
  const { page, problems } = await newPage();
  await page.goto(`${base}/viewer`);
  const pgm = wallPgm();
  // the document the service takes for this map.yaml, and its answer for it
  const expected = {
    map: {
      occupancy_grid: {
        image: pgm.toString('base64'),
        resolution: 0.1,
        origin: [-3, -2, 0],
        negate: false,
        occupied_thresh: 0.65,
        free_thresh: 0.196,
        mode: 'trinary',
      },
    },
  };
  const direct = await fetch(`${base}/v1/decompose`, {
    method: 'POST',
    headers: { 'content-type': 'application/json' },
    body: JSON.stringify(expected),
  });
  const answer = await direct.json();
  assert.equal(direct.status, 200, JSON.stringify(answer).slice(0, 300));
  assert.ok(answer.cells.length > 1, `the wall splits the room: ${answer.cells.length} cells`);

  const decomposed = page.waitForResponse((r) => r.url().endsWith('/v1/decompose'));
  await chooseFiles(page, [{ name: 'map.yaml', buffer: wallYaml() }, { name: 'map.pgm', buffer: pgm }]);
  const res = await decomposed;
  assert.deepEqual(JSON.parse(res.request().postData()), expected, 'the page sends what the yaml and image say');
  assert.equal(res.status(), 200);
  await page.waitForFunction((n) => document.querySelectorAll('#cells .cell').length === n, answer.cells.length);
  await statusSays(page, [`${answer.cells.length} cells cover the free space`]);
  // the grid is drawn under its cells: 60 × 40 pixels of 0.1 m (the page's product, as above)
  await page.waitForSelector('#grid');
  assert.equal(Number(await page.locator('#grid').getAttribute('width')), 60 * 0.1);
  assert.equal(Number(await page.locator('#grid').getAttribute('height')), 40 * 0.1);
  assert.deepEqual(JSON.parse(await page.inputValue('#document')), expected);
  await page.screenshot({ path: join(output, 'map-yaml.png') });
  assert.deepEqual(problems, []);
  await page.close();
});

test('a map.yaml that cannot be read, or without its image, is refused by name', async () => {
  const { page, problems } = await newPage();
  await page.goto(`${base}/viewer`);
  const pgm = wallPgm();
  // a line without its colon: the message names the file and the line
  const bad = Buffer.from('image: map.pgm\nresolution: 0.1\norigin [-3.0, -2.0, 0.0]\n');
  await chooseFiles(page, [{ name: 'map.yaml', buffer: bad }, { name: 'map.pgm', buffer: pgm }]);
  await statusSays(page, ['map.yaml', 'line 3', 'origin [-3.0, -2.0, 0.0]']);
  // the image the yaml names is not among the selected files
  await chooseFiles(page, [{ name: 'map.yaml', buffer: wallYaml('maps/floor2.pgm') }, { name: 'map.pgm', buffer: pgm }]);
  await statusSays(page, ['floor2.pgm', 'not among the selected files']);
  // an image alone: its yaml is asked for
  await chooseFiles(page, [{ name: 'map.pgm', buffer: pgm }]);
  await statusSays(page, ['map.pgm', 'map.yaml']);
  assert.equal(await page.locator('#cells .cell').count(), 0, 'nothing was loaded');
  // a yaml the page reads but the service refuses: the API's problem beside the document
  const refused = page.waitForResponse((r) => r.url().endsWith('/v1/decompose'));
  await chooseFiles(page, [{ name: 'map.yaml', buffer: wallYaml('map.pgm', '0.9') }, { name: 'map.pgm', buffer: pgm }]);
  const res = await refused;
  assert.equal(res.status(), 422);
  const problem = await res.json();
  await page.waitForSelector('#error:not([hidden])');
  const shown = await page.locator('#error').textContent();
  assert.ok(problem.errors.some((e) => e.pointer === '/map/occupancy_grid/free_thresh'), JSON.stringify(problem));
  assert.ok(shown.includes('/map/occupancy_grid/free_thresh'), shown);
  assert.ok((await page.$$eval('#echo mark', (ms) => ms.map((m) => m.textContent))).includes('0.9'));
  await statusSays(page, ['refused', '422']);
  assert.deepEqual(problems.filter((p) => !p.includes('422')), []);
  await page.close();
});

/** The point of a Bézier curve at s ∈ [0, 1] (de Casteljau), to check the page's independently. */
function bezierAt(points, s) {
  let p = points.map((q) => q.slice());
  for (let r = p.length - 1; r > 0; r--) {
    for (let i = 0; i < r; i++) p[i] = [p[i][0] + s * (p[i + 1][0] - p[i][0]), p[i][1] + s * (p[i + 1][1] - p[i][1])];
  }
  return p[0];
}

/** Moves the time slider to `t`; resolves with the time the page took (the slider's step rounds). */
async function scrub(page, t) {
  await page.$eval('#time', (el, t) => {
    el.value = String(t);
    el.dispatchEvent(new Event('input', { bubbles: true }));
  }, t);
  return page.evaluate(() => window.splinetrackViewer.time);
}

/** The planned robots' discs: id, centre, and what each is doing. */
const discs = (page) => page.$$eval('#fleet .fleet-robot', (cs) => cs.map((c) => ({
  id: c.dataset.robot, at: [Number(c.getAttribute('cx')), Number(c.getAttribute('cy'))], doing: c.dataset.doing, holding: c.classList.contains('holding'),
})));

const near = (p, q, tol = 1e-9) => Math.hypot(p[0] - q[0], p[1] - q[1]) <= tol;

test('a fleet on the current map: robots picked and typed, planned, drawn in their colours, played with their holds', async () => {
  const { page, problems } = await newPage();
  await page.goto(`${base}/viewer`);
  // the map, speed and parameters of examples/fleet-crossing.json (the form takes them)
  const crossing = JSON.parse(readFileSync(join(repo, 'examples', 'fleet-crossing.json'), 'utf8'));
  await page.fill('#document', JSON.stringify({ map: crossing.map, speed: crossing.speed, parameters: crossing.parameters }));
  const decomposed = page.waitForResponse((r) => r.url().endsWith('/v1/decompose'));
  await page.click('#load');
  await decomposed;
  await page.waitForSelector('#cells .cell');
  const p = crossing.parameters;
  // the first robot picked on the map (its start, then its goal), and its id typed
  const [east, north] = crossing.robots;
  await page.selectOption('#click-mode', 'fleet');
  for (const q of [east.start, east.goal]) {
    const at = await screenPoint(page, q);
    await page.mouse.click(at.x, at.y);
  }
  await page.waitForSelector('#fleet-robots tr[data-robot="0"]');
  const picked = await page.evaluate(() => window.splinetrackViewer.fleetRobots[0]);
  assert.ok(near(picked.start, east.start, 0.05) && near(picked.goal, east.goal, 0.05), JSON.stringify(picked));
  assert.equal(await page.locator('#fleet .fleet-start').count(), 1, 'its start is drawn');
  assert.equal(await page.locator('#route').count(), 0, 'a robot picked is not a route planned');
  // the second robot entered: Add a robot, then its id, start and goal typed
  await page.click('#fleet-add');
  const type = async (row, robot) => {
    const values = { id: robot.id, 'start-x': robot.start[0], 'start-y': robot.start[1], 'goal-x': robot.goal[0], 'goal-y': robot.goal[1] };
    for (const [name, v] of Object.entries(values)) {
      const input = `#fleet-robots tr[data-robot="${row}"] input.fleet-${name}`;
      await page.fill(input, String(v));
      await page.press(input, 'Tab');
    }
  };
  await page.fill('#fleet-robots tr[data-robot="0"] input.fleet-id', east.id);
  await page.press('#fleet-robots tr[data-robot="0"] input.fleet-id', 'Tab');
  await type(1, north);

  const planned = page.waitForResponse((r) => r.url().endsWith('/v1/fleet/plan'));
  await page.click('#fleet-plan');
  const res = await planned;
  const sent = JSON.parse(res.request().postData());
  // examples/fleet-crossing.json, but for where the clicks put the first robot
  assert.deepEqual(sent, Object.assign({}, crossing, { robots: [Object.assign({}, east, { start: picked.start, goal: picked.goal }), north] }));
  const fleet = await res.json();
  assert.equal(res.status(), 200, JSON.stringify(fleet).slice(0, 300));

  // each robot's route and tube, in its own colour, and its holds
  await page.waitForFunction((n) => document.querySelectorAll('#fleet .fleet-route').length === n, fleet.robots.length);
  const drawn = await page.$$eval('#fleet .fleet-route', (gs) => gs.map((g) => ({
    id: g.dataset.robot,
    tube: Number(g.querySelector('.fleet-tube').getAttribute('stroke-width')),
    colour: g.querySelector('.fleet-reference').getAttribute('stroke'),
    holds: Array.from(g.querySelectorAll('.fleet-hold')).map((h) => Number(h.dataset.segment)),
  })));
  assert.deepEqual(drawn.map((d) => d.id), fleet.robots.map((r) => r.id));
  fleet.robots.forEach((r, i) => {
    assert.equal(drawn[i].tube, 2 * r.plan.scenario.parameters.tube_radius, `${r.id}'s tube`);
    assert.deepEqual(drawn[i].holds, r.schedule.holds.map((h) => h.segment), `${r.id}'s holds`);
  });
  assert.equal(new Set(drawn.map((d) => d.colour)).size, fleet.robots.length, 'distinct colours');
  assert.equal(await text(page, 'makespan'), fmt(fleet.quality.makespan));
  assert.ok((await text(page, 'min-margin')).startsWith(fmt(fleet.separation.min_margin)));
  assert.equal(await text(page, 'lower-bound'), fmt(fleet.separation.lower_bound));
  const k = fleet.robots.findIndex((r) => r.schedule.holds.length > 0);
  assert.ok(k >= 0, 'a robot of the crossing holds');
  const holder = fleet.robots[k];
  assert.ok((await text(page, `robot-${k}`)).includes(`${holder.schedule.holds.length} holds`));
  await page.screenshot({ path: join(output, 'fleet.png') });

  // at t = 0 each robot is at its start; in the middle of a hold, at the end of the segment it
  // holds after, marked; after it, on its reference shifted by the hold; at the end, at its goal
  let positions = await discs(page);
  fleet.robots.forEach((r, i) => assert.ok(near(positions[i].at, r.plan.scenario.segments[0].control_points[0]), `${r.id} starts at its start`));
  const [h, next] = holder.schedule.holds;
  const segs = holder.plan.scenario.segments;
  let t = await scrub(page, h.t + h.duration / 2);
  assert.ok(t > h.t && t < h.t + h.duration, `t = ${t} in the hold`);
  positions = await discs(page);
  const cp = segs[h.segment].control_points;
  assert.ok(near(positions[k].at, cp[cp.length - 1]), `${holder.id} holds at the end of segment ${h.segment}`);
  assert.equal(positions[k].doing, 'holds');
  assert.ok(positions[k].holding, 'and is marked');
  const after = h.t + h.duration + Math.min(0.5, next ? (next.t - h.t - h.duration) / 2 : 0.5);
  t = await scrub(page, after);
  let local = t - holder.schedule.start_delay - h.duration;
  let e = 0;
  while (local > segs[e].duration) local -= segs[e++].duration;
  positions = await discs(page);
  assert.ok(near(positions[k].at, bezierAt(segs[e].control_points, local / segs[e].duration), 1e-6), `${holder.id} moves on after its hold`);
  assert.equal(positions[k].doing, 'moves');
  // the slider's end (its 0.01 s steps reach past the last arrival)
  t = await scrub(page, Number(await page.$eval('#time', (el) => el.max)));
  assert.ok(t >= Math.max(...fleet.robots.map((r) => r.arrival)), `t = ${t}`);
  positions = await discs(page);
  fleet.robots.forEach((r, i) => {
    const last = r.plan.scenario.segments[r.plan.scenario.segments.length - 1].control_points;
    assert.ok(near(positions[i].at, last[last.length - 1]), `${r.id} ends at its goal`);
  });
  // Play runs the shared clock
  await scrub(page, 0);
  await page.click('#play');
  await page.waitForFunction(() => window.splinetrackViewer.time > 0.05);
  await page.click('#play');

  // simulated: Roll out sends the fleet back, every robot starting in its tube, with the form's
  // noise (here at the fleet's disturbance bound); each robot then moves along its simulated path
  await page.fill('#noise', String(p.disturbance_bound));
  const simulated = page.waitForResponse((r) => r.url().endsWith('/v1/fleet/rollouts'));
  await page.click('#rollout');
  const simRes = await simulated;
  const simSent = JSON.parse(simRes.request().postData());
  assert.deepEqual(simSent.rollout, { start: 'tube', seed: 1, sample_every: 5, noise: { kind: 'uniform', bound: p.disturbance_bound, seed: 1 } });
  assert.deepEqual(simSent.fleet, fleet);
  const sim = await simRes.json();
  assert.equal(simRes.status(), 200, JSON.stringify(sim).slice(0, 300));
  await page.waitForSelector('#summary dd[data-key="robot-contacts"]');
  assert.equal(await text(page, 'robot-contacts'), String(sim.summary.robot_contacts));
  assert.equal(await text(page, 'wall-collisions'), String(sim.summary.wall_collisions));
  assert.equal(await text(page, 'arrived'), String(sim.summary.arrived));
  const sample = sim.robots[k].path[Math.floor(sim.robots[k].path.length / 2)];
  t = await scrub(page, sample[0]);
  assert.ok(Math.abs(t - sample[0]) < 1e-9, `t = ${t} for the sample at ${sample[0]}`);
  positions = await discs(page);
  assert.ok(near(positions[k].at, [sample[1], sample[2]], 1e-6), `${holder.id} at ${positions[k].at}, its path says ${sample}`);
  assert.equal(await page.locator('#fleet .fleet-ref').count(), fleet.robots.length, 'each reference is marked');
  await page.screenshot({ path: join(output, 'fleet-rollout.png') });

  // the link keeps the robots (it is not opened here, to keep the suite short: the first test
  // opens a route's link)
  await page.click('#link');
  assert.deepEqual(JSON.parse(decodeURIComponent(new URL(page.url()).hash.slice(1))).robots, sent.robots);

  // a refused fleet (two robots named alike) clears the picture and the numbers, shows the problem
  const row1 = '#fleet-robots tr[data-robot="1"] input.fleet-id';
  await page.fill(row1, east.id);
  await page.press(row1, 'Tab');
  const refused = page.waitForResponse((r) => r.url().endsWith('/v1/fleet/plan'));
  await page.click('#fleet-plan');
  const bad = await refused;
  assert.equal(bad.status(), 422);
  const problem = await bad.json();
  await page.waitForSelector('#error:not([hidden])');
  const shown = await page.locator('#error').textContent();
  assert.ok(shown.includes(problem.detail), shown);
  assert.ok(problem.errors.some((x) => x.pointer === '/robots/1/id') && shown.includes('/robots/1/id'), shown);
  assert.equal(await page.locator('#fleet .fleet-route').count(), 0, 'the routes are gone');
  assert.equal(await page.locator('#fleet .fleet-robot').count(), 0, 'the robots are gone');
  assert.equal(await page.locator('#summary dd').count(), 0, 'the numbers are gone');
  assert.equal(await page.locator('#fleet .fleet-start').count(), 2, 'the robots entered stay');
  assert.ok(await page.locator('#world .free').first().isVisible(), 'the map stays');
  assert.deepEqual(problems.filter((x) => !x.includes('422')), []);
  await page.close();
});
