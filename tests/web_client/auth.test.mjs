// Browser tests of access with a token (issue 14, docs/security.md): a real ivie-server with a
// viewer token; Chromium (playwright-core) without a credential gets the client's token page,
// a wrong token says so, the right one becomes an HttpOnly SameSite=Strict cookie (the token
// leaves the address bar) and then frames and a drag work; a viewer's upload is refused.
// Depends on: node (node:test), tests/web_client/node_modules/playwright-core, /usr/bin/chromium.
//
// node auth.test.mjs --server BIN --web-root DIR --shots DIR
// Exits 77 (CTest's SKIP_RETURN_CODE) when chromium or node_modules are missing.
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import { finish, freePort, launchBrowser, newPage as pageOf, shots, startServer } from './harness.mjs';

// A fresh token per run: the test must not pass with a token it already knows from elsewhere.
const TOKEN = [...crypto.getRandomValues(new Uint8Array(16))].map((b) => b.toString(16).padStart(2, '0')).join('');

let server;
let context;
let base;
const dataRoot = fs.mkdtempSync(path.join(os.tmpdir(), 'ivie-web-auth-'));

before(async () => {
  const port = await freePort();
  base = `http://127.0.0.1:${port}`;
  // The request log is kept (not --quiet): the test reads it for the token.
  server = await startServer(base, ['--port', String(port), '--data-root', dataRoot, '--token', TOKEN, '--upload-quota', '16M']);
  context = await launchBrowser();
});

after(() => finish(context, server, dataRoot));

// The browser logs each refused request as a console error: expected here.
const withoutRefusals = (errors) => errors.filter((e) => !/status of 4\d\d/.test(e));

const newPage = () => pageOf(context);

test('a stranger gets 401 JSON from the API and the token page in the browser', async () => {
  const r = await fetch(`${base}/api/v1/volumes`);
  assert.equal(r.status, 401);
  const body = await r.json();
  assert.equal(body.error.code, 'unauthorized');
  assert.equal(body.error.field, 'Authorization');

  const page = await newPage();
  await page.goto(`${base}/`);
  const dialog = page.locator('#token-page');
  await dialog.waitFor({ state: 'visible', timeout: 20000 });
  assert.match(await page.locator('#token-reason').textContent(), /needs a token/);
  await page.screenshot({ path: path.join(shots, 'auth-01-token-page.png') });

  // A wrong token: the server sends the browser back to the page, which says so.
  await page.fill('#token-input', 'not-the-token');
  await page.click('#token-open');
  // The new page's words (the old one said "needs a token").
  await page.waitForFunction(() => /not accepted/.test(document.getElementById('token-reason')?.textContent || ''),
    null, { timeout: 20000 });
  assert.ok(await dialog.isVisible());
  assert.ok(!page.url().includes('not-the-token'), page.url());
  assert.deepEqual(withoutRefusals(page.errors), []);
  await page.close();
});

test('the token link becomes an HttpOnly cookie, then frames and a drag work', async () => {
  const page = await newPage();
  await page.goto(`${base}/?token=${TOKEN}`);
  // The token has left the address bar and is not readable by scripts.
  assert.equal(page.url(), `${base}/`);
  const cookies = await context.cookies(base);
  const c = cookies.find((k) => k.name === 'ivie_auth');
  assert.ok(c, JSON.stringify(cookies));
  assert.equal(c.httpOnly, true);
  assert.equal(c.sameSite, 'Strict');
  assert.notEqual(c.value, TOKEN);
  assert.equal(await page.evaluate(() => document.cookie.includes('ivie_auth')), false);

  await page.waitForFunction(() => window.ivie?.viewer?.stats.stillFrames > 0, null, { timeout: 60000 });
  await page.evaluate(() => window.ivie.settled());
  assert.equal(await page.locator('#token-page').count(), 0, 'no token page with a valid cookie');
  const before = await page.evaluate(() => ({ ...window.ivie.viewer.stats }));
  const eye0 = await page.evaluate(() => window.ivie.scene.camera.eye);
  const box = await page.locator('#viewer').boundingBox();
  const cx = box.x + box.width / 2;
  const cy = box.y + box.height / 2;
  await page.mouse.move(cx, cy);
  await page.mouse.down();
  for (let i = 1; i <= 20; i++) {
    await page.mouse.move(cx + (i * 200) / 20, cy + (i * 60) / 20);
    await page.waitForTimeout(25);
  }
  await page.mouse.up();
  await page.waitForFunction((n) => window.ivie.viewer.stats.stillFrames > n, before.stillFrames, { timeout: 30000 });
  await page.evaluate(() => window.ivie.settled());
  const after = await page.evaluate(() => ({ ...window.ivie.viewer.stats }));
  const eye1 = await page.evaluate(() => window.ivie.scene.camera.eye);
  assert.notDeepEqual(eye1, eye0, 'the drag turned the view');
  assert.ok(after.stillFrames > before.stillFrames, 'a still frame after the drag');
  // The server holds the turned view: the session answers with the cookie.
  const held = await page.evaluate(async () => (await fetch(`/api/v1/sessions/${window.ivie.sessionId}`)).status);
  assert.equal(held, 200);
  await page.screenshot({ path: path.join(shots, 'auth-02-after-drag.png') });

  // A viewer token may not upload: 403 naming the credential.
  const upload = await page.evaluate(async () => {
    const r = await fetch('/api/v1/volumes?name=x.tif', { method: 'POST', body: 'xx' });
    return { status: r.status, body: await r.json() };
  });
  assert.equal(upload.status, 403);
  assert.equal(upload.body.error.field, 'Authorization');
  assert.deepEqual(withoutRefusals(page.errors), []);
  await page.close();
});

test('the server log names the role and never the token', async () => {
  assert.match(server.log(), /GET \/api\/v1\/volumes 200 [\d.]+ms - viewer#1/);
  assert.ok(!server.log().includes(TOKEN), 'the token is in the server log');
});
