// What the browser tests share: their command line, playwright-core and Debian's chromium (exit
// 77, CTest's SKIP_RETURN_CODE, when either is missing), a free loopback port, a real ivie-server
// started and waited for, a fresh headless browser profile, and pages that collect their console
// errors. Depends on: node, tests/web_client/node_modules/playwright-core, /usr/bin/chromium.
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));

// --name value pairs of the command line as an object.
export const args = Object.fromEntries(process.argv.slice(2).reduce((acc, a, i, all) =>
  (a.startsWith('--') ? [...acc, [a.slice(2), all[i + 1]]] : acc), []));

const CHROMIUM = process.env.IVIE_CHROMIUM || '/usr/bin/chromium';
const PW = path.join(here, 'node_modules', 'playwright-core', 'index.mjs');
for (const [what, file] of [['chromium', CHROMIUM], ['playwright-core (run deploy/install-deps.sh)', PW]]) {
  if (!fs.existsSync(file)) {
    console.log(`SKIP: ${what} not found at ${file}`);
    process.exit(77);
  }
}
for (const k of ['server', 'shots']) if (!args[k]) throw new Error(`--${k} is required`);
const { chromium } = await import(PW);

// The screenshot folder (--shots), made.
export const shots = args.shots;
fs.mkdirSync(shots, { recursive: true });

// A free loopback port (CTest may run other servers at the same time).
export async function freePort() {
  return new Promise((resolve, reject) => {
    const s = net.createServer();
    s.on('error', reject);
    s.listen(0, '127.0.0.1', () => {
      const { port } = s.address();
      s.close(() => resolve(port));
    });
  });
}

// Starts --server with `flags` (and --web-root when given) and resolves once /healthz answers at
// `base`: { process, log() } (the server's output so far, each line through `stamp`). auto's
// calibration cache: the suite's (ctest sets XDG_CACHE_HOME), else one beside the screenshots, so
// that it runs once per build folder.
export async function startServer(base, flags, stamp = (d) => String(d)) {
  const all = [...flags];
  if (args['web-root']) all.push('--web-root', args['web-root']);
  const env = { ...process.env, XDG_CACHE_HOME: process.env.XDG_CACHE_HOME || path.join(shots, '..', 'web_client_cache') };
  let text = '';
  const server = spawn(args.server, all, { stdio: ['ignore', 'pipe', 'pipe'], env });
  server.on('error', (e) => (text += `cannot start ${args.server}: ${e.message}\n`));
  server.stdout.on('data', (d) => (text += stamp(d)));
  server.stderr.on('data', (d) => (text += stamp(d)));
  const handle = { process: server, log: () => text, note: (line) => (text += line) };
  const deadline = Date.now() + 30000;
  for (;;) {
    if (server.exitCode !== null) throw new Error(`ivie-server exited (${server.exitCode}):\n${text}`);
    try {
      if ((await fetch(`${base}/healthz`)).ok) return handle;
    } catch {
      // Not listening yet.
    }
    if (Date.now() > deadline) throw new Error(`ivie-server not ready in 30 s:\n${text}`);
    await new Promise((r) => setTimeout(r, 100));
  }
}

// A headless chromium with a fresh profile at 1280x800 and no network chatter (the machine has
// no internet).
export async function launchBrowser() {
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'ivie-chromium-'));
  return chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM,
    headless: true,
    viewport: { width: 1280, height: 800 },
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--disable-quic'],
  });
}

// A new page of `context` whose page errors and console errors collect in page.errors.
export async function newPage(context) {
  const page = await context.newPage();
  page.errors = [];
  page.on('pageerror', (e) => page.errors.push(e.message));
  page.on('console', (m) => m.type() === 'error' && page.errors.push(m.text()));
  return page;
}

// Closes the browser, stops the server, removes its data root, and keeps the server's log in
// $IVIE_SERVER_LOG when that is set.
export async function finish(context, server, dataRoot) {
  await context?.close();
  server?.process.kill('SIGTERM');
  fs.rmSync(dataRoot, { recursive: true, force: true });
  if (process.env.IVIE_SERVER_LOG) fs.writeFileSync(process.env.IVIE_SERVER_LOG, server?.log() ?? '');
}
