// The configurator page's shown frame as RGBA bytes, read back through a canvas in the page, and
// the mean absolute difference of two such frames (the same size). Shared by the browser tests.
import assert from "node:assert/strict";

export function viewPixels(page) {
  return page.evaluate(() => {
    const img = document.getElementById("view");
    const c = document.createElement("canvas");
    c.width = img.naturalWidth; c.height = img.naturalHeight;
    const g = c.getContext("2d");
    g.drawImage(img, 0, 0);
    return Array.from(g.getImageData(0, 0, c.width, c.height).data);
  });
}

export function meanDiff(a, b) {
  assert.equal(a.length, b.length, "same-sized frames");
  let d = 0;
  for (let i = 0; i < a.length; ++i) d += Math.abs(a[i] - b[i]);
  return d / a.length;
}
