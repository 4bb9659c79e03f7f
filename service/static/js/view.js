// What the canvas shows: a centre in map units (the raster's CRS) and map units per
// CSS pixel, north up. Screen coordinates are CSS pixels from the canvas' top-left.

export class View {
  constructor(canvas) {
    this.canvas = canvas;
    this.cx = 0;
    this.cy = 0;
    this.mpp = 1;
    this.minMpp = 0.01;
    this.maxMpp = 1e6;
    this.resolution = 1; // the raster's cell size in map units
  }

  get width() { return this.canvas.clientWidth; }

  get height() { return this.canvas.clientHeight; }

  mapToScreen(x, y) {
    return [(x - this.cx) / this.mpp + this.width / 2, (this.cy - y) / this.mpp + this.height / 2];
  }

  screenToMap(sx, sy) {
    return [this.cx + (sx - this.width / 2) * this.mpp, this.cy - (sy - this.height / 2) * this.mpp];
  }

  // [minx, miny, maxx, maxy] of the visible map.
  bbox() {
    const [minx, maxy] = this.screenToMap(0, 0);
    const [maxx, miny] = this.screenToMap(this.width, this.height);
    return [minx, miny, maxx, maxy];
  }

  // Show the whole of `bounds`; zoom limits follow from the raster's cell size and
  // `whole` (the raster's bounds: one may zoom out to 4 times the whole raster).
  fit(bounds, resolution, whole = bounds) {
    const [minx, miny, maxx, maxy] = bounds;
    this.cx = (minx + maxx) / 2;
    this.cy = (miny + maxy) / 2;
    const w = Math.max(this.width, 1);
    const h = Math.max(this.height, 1);
    this.mpp = Math.max((maxx - minx) / w, (maxy - miny) / h) * 1.04;
    this.resolution = Math.min(...resolution);
    this.minMpp = this.resolution / 40;
    this.maxMpp = Math.max((whole[2] - whole[0]) / w, (whole[3] - whole[1]) / h) * 4.16;
    this.mpp = Math.max(this.mpp, this.minMpp);
  }

  set(cx, cy, mpp) {
    this.cx = cx;
    this.cy = cy;
    this.mpp = Math.min(Math.max(mpp, this.minMpp), this.maxMpp);
  }

  // Zoom by `factor` (> 1 zooms in), keeping the map point under (sx, sy) in place.
  zoomAt(sx, sy, factor) {
    const [x, y] = this.screenToMap(sx, sy);
    this.mpp = Math.min(Math.max(this.mpp / factor, this.minMpp), this.maxMpp);
    this.cx = x - (sx - this.width / 2) * this.mpp;
    this.cy = y + (sy - this.height / 2) * this.mpp;
  }

  panBy(dx, dy) {
    this.cx -= dx * this.mpp;
    this.cy += dy * this.mpp;
  }
}
