// Drives the page of `shadowlayers view` in Debian's headless chromium.
//
//   node view_test.mjs PAGE.html OUT_DIR ACTIONS_JSON
//
// Loads the page from file://, fails on any other request (the page must be
// self-contained), writes the canvas as raw RGBA to OUT_DIR/before.rgba, runs
// the actions ([{id, fill}] | [{id, press, times}] | [{id, click: true}]) as a
// user would, then writes OUT_DIR/after.rgba and OUT_DIR/command.txt (the
// command line the page shows). Exit 0 on success, 77 when chromium or
// playwright-core is missing, 1 on failure.
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

const [pagePath, outDir, actionsJson] = process.argv.slice(2);
if (!pagePath || !outDir || !actionsJson) {
  console.error('usage: node view_test.mjs PAGE.html OUT_DIR ACTIONS_JSON');
  process.exit(2);
}
const executablePath = process.env.SL_CHROMIUM || '/usr/bin/chromium';
if (!fs.existsSync(executablePath)) {
  console.log(`skipped: ${executablePath} is missing (apt-get install chromium)`);
  process.exit(77);
}
let chromium;
try {
  ({ chromium } = await import('playwright-core'));
} catch (e) {
  console.log('skipped: playwright-core is missing (run tools/deps-browser.sh)');
  process.exit(77);
}

const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'sl-chromium-'));
let context;
try {
  context = await chromium.launchPersistentContext(userDataDir, {
    executablePath,
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  const page = context.pages()[0] || await context.newPage();
  const url = pathToFileURL(path.resolve(pagePath)).href;
  const foreign = [];
  page.on('request', (req) => { if (req.url() !== url) foreign.push(req.url()); });
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.goto(url, { waitUntil: 'load' });
  await page.waitForFunction(() => Number(document.body.dataset.renders) >= 1);

  const pixels = () => page.evaluate(() => {
    const c = document.getElementById('view');
    return Array.from(c.getContext('2d').getImageData(0, 0, c.width, c.height).data);
  });
  fs.writeFileSync(path.join(outDir, 'before.rgba'), Buffer.from(await pixels()));

  for (const a of JSON.parse(actionsJson)) {
    const el = page.locator('#' + a.id);
    if (a.fill !== undefined) await el.fill(String(a.fill));
    if (a.press) {
      await el.focus();
      for (let i = 0; i < (a.times || 1); i++) await page.keyboard.press(a.press);
    }
    if (a.click) await el.click();
  }
  fs.writeFileSync(path.join(outDir, 'after.rgba'), Buffer.from(await pixels()));
  fs.writeFileSync(path.join(outDir, 'command.txt'), await page.locator('#command').innerText());
  if (foreign.length) throw new Error('the page requested ' + foreign.join(', '));
  if (errors.length) throw new Error('page errors: ' + errors.join('; '));
  await context.close();
  context = null;
  console.log('view_test: ok');
} catch (e) {
  console.error('view_test: ' + (e && e.stack ? e.stack : e));
  process.exitCode = 1;
} finally {
  if (context) await context.close().catch(() => {});
  fs.rmSync(userDataDir, { recursive: true, force: true });
}
