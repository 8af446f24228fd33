// Shared by the browser tests: start `osteon view` on files, open the page in Debian's
// headless Chromium (playwright-core, never a downloaded browser), collect console
// errors, and find the real data.
import { spawn, execFileSync } from 'node:child_process';
import { existsSync, mkdtempSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import assert from 'node:assert/strict';
import { chromium } from 'playwright-core';

export const ROOT = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
export const BIN = process.env.OSTEON_BIN || path.join(ROOT, 'target/release/osteon');
export const CHROMIUM = process.env.OSTEON_CHROMIUM || '/usr/bin/chromium';
const CI = process.env.CI === 'true';

/** Why the browser tests cannot run here, or null. Under CI=true nothing may be missing. */
export function missing() {
  const why = !existsSync(BIN) ? `${BIN} is not built (make build)` : !existsSync(CHROMIUM) ? `no Chromium at ${CHROMIUM} (apt-get install chromium)` : null;
  if (why && CI) throw new Error(`CI: ${why}`);
  return why;
}

/** The real data folder (OSTEON_DATA, default ../shared/data), or null with a message. */
export function data(...parts) {
  const dir = path.resolve(ROOT, process.env.OSTEON_DATA || '../shared/data');
  if (!existsSync(dir)) {
    if (CI) throw new Error(`CI: the real data folder ${dir} is missing`);
    return null;
  }
  return path.join(dir, ...parts);
}

export function tempDir() {
  return mkdtempSync(path.join(tmpdir(), 'osteon-viewer-test-'));
}

/** Runs the osteon command line and returns its stdout. */
export function osteon(...args) {
  return execFileSync(BIN, args, { encoding: 'utf8', stdio: ['ignore', 'pipe', 'pipe'] });
}

/** Starts `osteon view --no-open ARGS` and resolves when it prints its URL. */
export function startViewer(args) {
  return new Promise((resolve, reject) => {
    const child = spawn(BIN, ['view', '--no-open', ...args], { stdio: ['ignore', 'pipe', 'pipe'] });
    let out = '', err = '';
    const timer = setTimeout(() => { child.kill(); reject(new Error(`no URL printed in 30 s: ${out}${err}`)); }, 30000);
    child.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/http:\/\/127\.0\.0\.1:(\d+)\//);
      if (m) {
        clearTimeout(timer);
        resolve({ url: m[0], port: Number(m[1]), child, stderr: () => err, stop: () => child.kill('SIGINT') });
      }
    });
    child.stderr.on('data', (d) => { err += d; });
    child.on('exit', (code) => { clearTimeout(timer); reject(new Error(`osteon view exited (${code}): ${err}`)); });
  });
}

export async function launch() {
  return chromium.launch({
    executablePath: CHROMIUM,
    headless: true,
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
  });
}

/** Opens the viewer's page; `errors` collects console errors and uncaught exceptions. */
export async function openPage(browser, url, { width = 900, height = 540 } = {}) {
  const page = await browser.newPage({ viewport: { width, height } });
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.goto(url);
  await page.waitForFunction(() => window.osteon && window.osteon.firstFrame !== null && window.osteon.loading() === 0, null, { timeout: 60000 });
  return { page, errors };
}

/** A PNG of the 3D view only. */
export async function shot(page) {
  await page.evaluate(() => window.osteon.render());
  return page.locator('#view canvas').screenshot();
}

/** Pauses and moves the timeline to `t` through its slider, as a user would. */
export async function scrub(page, t) {
  await page.evaluate(() => { window.osteon.state.playing = false; });
  await page.locator('#time').evaluate((el, t) => {
    el.value = String(t);
    el.dispatchEvent(new Event('input', { bubbles: true }));
  }, t);
  await page.evaluate(() => window.osteon.render());
}

/**
 * `osteon view FILES` and a page on it for `body({ v, page })`; then no console error
 * may have happened (but those `allow` accepts), and both are closed.
 */
export async function withPage(browser, files, body, allow = () => false) {
  const v = await startViewer(files);
  try {
    const { page, errors } = await openPage(browser, v.url);
    await body({ v, page });
    assert.deepEqual(errors.filter((e) => !allow(e)), []);
    await page.close();
  } finally {
    v.stop();
  }
}
