// Open a report in headless Chromium (no network), drive each 3D replay and save canvas screenshots.
// node shoot.mjs REPORT.html OUT_DIR [CHROMIUM]  ->  prints JSON: per run, per frame shot, the PNG and
// the canvas pixels of the actual and target incisor; the requests that left the file; page errors.
import { chromium } from 'playwright-core';

const [html, outDir, executablePath = '/usr/bin/chromium'] = process.argv.slice(2);
const browser = await chromium.launch({
  executablePath, args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
});
const result = { runs: {}, requests: [], errors: [] };
try {
  const page = await browser.newPage({ viewport: { width: 1400, height: 900 } });
  page.on('pageerror', (e) => result.errors.push(String(e)));
  page.on('console', (m) => m.type() === 'error' && result.errors.push(m.text()));
  await page.route('**/*', (route) => {
    const url = route.request().url();
    if (url.startsWith('file:')) return route.continue();
    result.requests.push(url);
    return route.abort();
  });
  await page.goto(`file://${html}`);
  await page.waitForFunction(() => window.jawReplayReady === true, null, { timeout: 60000 });
  const labels = await page.evaluate(() => Object.keys(window.jawReplays));
  for (const [r, label] of labels.entries()) {
    const view = page.locator('.jaw-replay').nth(r);
    const info = await page.evaluate((l) => ({ nFrames: window.jawReplays[l].nFrames }), label);
    const last = info.nFrames - 1;
    info.shots = {};
    for (const k of [0, last]) {
      // Through the slider, as a user drags it.
      await view.locator('input').evaluate((el, value) => {
        el.value = String(value);
        el.dispatchEvent(new Event('input'));
      }, k);
      const png = `${outDir}/${label}_${k}.png`;
      await view.locator('canvas').screenshot({ path: png });
      info.shots[k] = await page.evaluate(([l, png]) => {
        const v = window.jawReplays[l];
        return { png, frame: v.frame, label: v.label.value,
                 incisor_px: v.project(v.data.incisor_m[v.frame]), target_px: v.project(v.data.target_incisor_m[v.frame]) };
      }, [label, png]);
    }
    // Play from the start at 1x until the view reaches the last frame.
    await view.locator('select').selectOption('1');
    await view.locator('input').evaluate((el) => { el.value = '0'; el.dispatchEvent(new Event('input')); });
    await view.locator('button').click();
    await page.waitForFunction((l) => !window.jawReplays[l].playing, label, { timeout: 60000 });
    info.played_to = await page.evaluate((l) => window.jawReplays[l].frame, label);
    result.runs[label] = info;
  }
  if (process.env.JAW_REPLAY_PAGE_PNG) {
    await page.locator('.jaw-replay').first().scrollIntoViewIfNeeded();
    await page.locator('.jaw-replay').first().screenshot({ path: process.env.JAW_REPLAY_PAGE_PNG });
  }
} finally {
  await browser.close();
}
console.log(JSON.stringify(result));
