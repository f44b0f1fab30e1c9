// The page of the browser test: potree-core loads /cloud/metadata.json, the loop updates Potree's
// level of detail and renders until no node is loading and the visible points stopped changing,
// then the canvas (PNG) and Potree's counts are posted to /result. Errors go to /result too.
import * as THREE from 'three';
import { Potree, PointSizeType, PointShape, PointColorType } from 'potree-core';

const q = new URLSearchParams(location.search);
const nums = (k) => q.get(k).split(',').map(Number);

async function post(body) {
  await fetch('/result', { method: 'POST', body: JSON.stringify(body) });
}

window.addEventListener('error', (e) => post({ error: 'page error: ' + e.message }));
window.addEventListener('unhandledrejection', (e) => post({ error: 'page error: ' + e.reason }));

async function main() {
  const w = Number(q.get('w')), h = Number(q.get('h'));
  const renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1);
  renderer.setSize(w, h);
  renderer.setClearColor(0x000000, 1);
  document.body.appendChild(renderer.domElement);

  const [ex, ey, ez] = nums('eye');
  const [qw, qx, qy, qz] = nums('quat');
  const camera = new THREE.PerspectiveCamera(Number(q.get('fov')), w / h, 0.01, 10000);
  camera.position.set(ex, ey, ez);
  camera.quaternion.set(qx, qy, qz, qw);
  camera.updateMatrixWorld(true);

  const scene = new THREE.Scene();
  const potree = new Potree();
  potree.pointBudget = 100000000;
  const pco = await potree.loadPointCloud('metadata.json', '/cloud/');
  pco.material.pointSizeType = PointSizeType.FIXED;
  pco.material.shape = PointShape.SQUARE;
  pco.material.size = Number(q.get('size'));
  pco.material.minSize = 1;
  pco.material.pointColorType = PointColorType.RGB;
  // potree-core 2.0.15 converts colours from sRGB to linear by default (input sRGB, output
  // linear), and its conversion picks the linear segment of the sRGB curve above the cut-off
  // (mix() with swapped arguments): every colour is multiplied by 12.92 and drawn white. Equal
  // encodings skip the conversion; the exported colours are then drawn as they are
  // (docs/interop.md).
  pco.material.outputColorEncoding = pco.material.inputColorEncoding;
  scene.add(pco);

  let last = -1, stable = 0, frames = 0, result = null;
  const deadline = performance.now() + Number(q.get('timeout_ms') || 60000);
  await new Promise((resolve, reject) => {
    function frame() {
      frames++;
      result = potree.updatePointClouds([pco], camera, renderer);
      renderer.render(scene, camera);
      const loading = pco.pcoGeometry.numNodesLoading;
      if (loading === 0 && result.numVisiblePoints === last && last > 0) stable++;
      else stable = 0;
      last = result.numVisiblePoints;
      if (stable >= 10) return resolve();
      if (performance.now() > deadline)
        return reject(new Error(`still loading after the timeout (${last} points visible)`));
      requestAnimationFrame(frame);
    }
    requestAnimationFrame(frame);
  });
  const gl = renderer.getContext();
  await post({
    png: renderer.domElement.toDataURL('image/png'),
    visible_points: result.numVisiblePoints,
    visible_nodes: result.visibleNodes.length,
    frames,
    position: pco.position.toArray(),
    gl_renderer: gl.getParameter(gl.RENDERER),
  });
}

main().catch((e) => post({ error: 'page error: ' + (e && e.stack ? e.stack : e) }));
