// telerobot-bench-latency (issue 9) runs against a telerobotd of its own and reports what the
// server timed: every increment and every estop it sent (by POST and by stream message) timed
// from its arrival to the cycle that acted on it. The figures themselves are the benchmark's to
// print (README, Performance), never asserted here.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { execFile } from 'node:child_process';
import { promisify } from 'node:util';

const exec = promisify(execFile);
const BENCH = process.env.TELEROBOT_BENCH_LATENCY;
const TELEROBOTD = process.env.TELEROBOTD;

test('the latency benchmark times every increment and estop it sends, and prints the figures as JSON', async () => {
  const { stdout } = await exec(BENCH, ['--samples', '6', '--telerobotd', TELEROBOTD], { timeout: 120000 });
  const out = JSON.parse(stdout);
  assert.equal(out.samples, 6);
  assert.deepEqual(out.timed, { increment: 6, estop: 6 }, 'each request was timed once by the server');
  for (const key of ['increment_to_cycle_us', 'estop_to_cycle_us']) {
    const q = out[key];
    for (const p of ['p50', 'p99', 'max']) assert.ok(Number.isFinite(q[p]) && q[p] > 0, `${key}.${p}: ${q[p]}`);
    assert.ok(q.p50 <= q.p99 && q.p99 <= q.max + 1, `${key} ordered: ${JSON.stringify(q)}`);
    // At least the rest of a control period, at most what a stalled machine could explain.
    assert.ok(q.max < 1e6, `${key}.max: ${q.max} µs`);
  }
  assert.equal(typeof out.loop.realtime_scheduling, 'boolean');
  // An estop that comes while the loop sleeps (most of each period) zeroes the servo commands
  // at once, not at the next period.
  assert.ok(Number.isInteger(out.estops_between_cycles) && out.estops_between_cycles >= 1 &&
    out.estops_between_cycles <= 6, `estops acted on between cycles: ${out.estops_between_cycles}`);
});
