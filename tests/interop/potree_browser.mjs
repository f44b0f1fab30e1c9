// Opens a Potree 2.0 export in headless Chromium and saves what the page rendered.
//
//   node potree_browser.mjs --cloud DIR --modules NODE_MODULES --out shot.png [--json out.json]
//        --eye x,y,z --quat w,x,y,z --fov DEG [--width 640 --height 480 --size 3]
//        [--chromium chromium] [--timeout 120]
//
// Serves the page (tests/interop/potree), the npm packages and the export on 127.0.0.1 (with
// HTTP Range requests, which Potree's loader uses for hierarchy.bin and octree.bin), starts
// Chromium on the page, waits for the page to post its canvas, writes it and exits 0. A page
// error, a Chromium that exits early or the timeout: a one-line message and exit 1.
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import http from 'node:http';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const args = { width: '640', height: '480', size: '3', chromium: 'chromium', timeout: '120' };
for (let i = 2; i < process.argv.length; i += 2) {
  const k = process.argv[i];
  if (!k.startsWith('--') || i + 1 >= process.argv.length) fail(`bad argument ${k}`);
  args[k.slice(2)] = process.argv[i + 1];
}
for (const k of ['cloud', 'modules', 'out', 'eye', 'quat', 'fov'])
  if (!args[k]) fail(`missing --${k}`);

function fail(msg) {
  process.stderr.write(`potree_browser: ${msg}\n`);
  process.exit(1);
}

const roots = { page: path.join(here, 'potree'), modules: args.modules, cloud: args.cloud };
const types = { '.html': 'text/html', '.js': 'text/javascript', '.json': 'application/json' };

let chromium = null;
let finished = false;
function finish(code, msg) {
  if (finished) return;
  finished = true;
  if (msg) process.stderr.write(`potree_browser: ${msg}\n`);
  if (chromium && chromium.exitCode === null) {
    try { process.kill(-chromium.pid, 'SIGKILL'); } catch { chromium.kill('SIGKILL'); }
  }
  server.close();
  setTimeout(() => process.exit(code), 100);
}

function serveFile(req, res, file) {
  fs.stat(file, (err, st) => {
    if (err || !st.isFile()) {
      res.writeHead(404).end();
      return;
    }
    const headers = { 'Content-Type': types[path.extname(file)] || 'application/octet-stream',
                      'Accept-Ranges': 'bytes' };
    const range = /^bytes=(\d+)-(\d+)$/.exec(req.headers.range || '');
    if (range) {
      const a = Number(range[1]), b = Math.min(Number(range[2]), st.size - 1);
      if (a > b) {
        res.writeHead(416, { 'Content-Range': `bytes */${st.size}` }).end();
        return;
      }
      headers['Content-Range'] = `bytes ${a}-${b}/${st.size}`;
      headers['Content-Length'] = b - a + 1;
      res.writeHead(206, headers);
      fs.createReadStream(file, { start: a, end: b }).pipe(res);
    } else {
      headers['Content-Length'] = st.size;
      res.writeHead(200, headers);
      fs.createReadStream(file).pipe(res);
    }
  });
}

const server = http.createServer((req, res) => {
  const url = new URL(req.url, 'http://127.0.0.1');
  if (req.method === 'POST' && url.pathname === '/result') {
    const parts = [];
    req.on('data', (d) => parts.push(d));
    req.on('end', () => {
      res.writeHead(204).end();
      let r;
      try {
        r = JSON.parse(Buffer.concat(parts).toString());
      } catch {
        return finish(1, 'the page posted a result that is not JSON');
      }
      if (r.error) return finish(1, r.error.split('\n')[0]);
      const png = Buffer.from(r.png.replace(/^data:image\/png;base64,/, ''), 'base64');
      fs.writeFileSync(args.out, png);
      delete r.png;
      if (args.json) fs.writeFileSync(args.json, JSON.stringify(r) + '\n');
      process.stdout.write(JSON.stringify(r) + '\n');
      finish(0);
    });
    return;
  }
  const [, top, ...rest] = url.pathname.split('/');
  const root = roots[top];
  const rel = path.normalize(decodeURIComponent(rest.join('/')));
  if (!root || rel.startsWith('..') || path.isAbsolute(rel)) {
    res.writeHead(404).end();
    return;
  }
  serveFile(req, res, path.join(root, rel));
});

server.listen(0, '127.0.0.1', () => {
  const port = server.address().port;
  const query = new URLSearchParams({ w: args.width, h: args.height, eye: args.eye,
                                      quat: args.quat, fov: args.fov, size: args.size,
                                      timeout_ms: String(Number(args.timeout) * 1000 - 5000) });
  const page = `http://127.0.0.1:${port}/page/index.html?${query}`;
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'pw-chromium-'));
  chromium = spawn(args.chromium, [
    '--headless=new', '--no-sandbox', '--no-first-run', '--disable-dev-shm-usage',
    '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist',
    `--user-data-dir=${profile}`, `--window-size=${args.width},${args.height}`, page,
  ], { stdio: ['ignore', 'ignore', 'pipe'], detached: true });
  let log = '';
  chromium.stderr.on('data', (d) => { log = (log + d).slice(-4000); });
  chromium.on('error', (e) => finish(1, `cannot start ${args.chromium}: ${e.message}`));
  chromium.on('exit', (code) => {
    fs.rmSync(profile, { recursive: true, force: true });
    const lastLine = log.trim().split('\n').pop() || '';
    finish(1, `${args.chromium} exited (${code}) before the page posted a result: ${lastLine}`);
  });
  setTimeout(() => finish(1, `no result from the page after ${args.timeout} s`),
             Number(args.timeout) * 1000);
});
