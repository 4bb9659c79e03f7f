// What is drawn on the canvas, bottom to top; each layer has draw(ctx, view).

export const COLOURS = {
  route: 'rgb(214, 0, 122)',
  start: 'rgb(26, 152, 80)',
  destination: 'rgb(215, 25, 28)',
  ink: '#141414',
  outline: 'rgba(20, 20, 20, 0.6)',
  // lighter than the route (pastel, thinner), one per alternative after the optimum
  alternatives: ['rgb(120, 180, 240)', 'rgb(250, 190, 100)', 'rgb(140, 215, 140)',
    'rgb(205, 170, 240)'],
  waypointFill: 'rgba(255, 255, 255, 0.85)',
  waypointLine: 'rgba(20, 20, 20, 0.55)',
  reachFill: 'rgba(40, 110, 220, 0.22)',
  reachLine: 'rgb(20, 70, 170)',
  obstacle: 'rgb(230, 120, 0)',
};

// Markers grow as one zooms in and shrink as one zooms out (0.6 .. 1.3 of their size at
// about 3 screen pixels a cell).
export function markerScale(view) {
  const cellPx = view.resolution / view.mpp;
  return Math.min(1.3, Math.max(0.6, 1 + 0.2 * Math.log2(cellPx / 3)));
}

// Shaded relief (relief.png) multiplied over the costs at half strength: each pixel keeps
// its cost colour, times 0.5 + 0.5 x illumination.
export const RELIEF_STRENGTH = 0.5;
export class ReliefLayer {
  constructor() { this.clear(); }

  clear() {
    this.image = null;
    this.bbox = null;
  }

  draw(ctx, view) {
    if (!this.image) return;
    const [x0, y0] = view.mapToScreen(this.bbox[0], this.bbox[3]);
    const [x1, y1] = view.mapToScreen(this.bbox[2], this.bbox[1]);
    ctx.save();
    ctx.globalCompositeOperation = 'multiply';
    ctx.globalAlpha = RELIEF_STRENGTH;
    ctx.imageSmoothingEnabled = false;
    ctx.drawImage(this.image, x0, y0, x1 - x0, y1 - y0);
    ctx.restore();
  }
}

// The cost raster: the last preview.png fetched, drawn at the bbox it was asked for.
export class TerrainLayer {
  constructor() { this.clear(); }

  clear() {
    this.image = null;
    this.bbox = null;
    this.bounds = null;
  }

  set(image, bbox) {
    this.image = image;
    this.bbox = bbox;
  }

  draw(ctx, view) {
    if (this.image) {
      const [x0, y0] = view.mapToScreen(this.bbox[0], this.bbox[3]);
      const [x1, y1] = view.mapToScreen(this.bbox[2], this.bbox[1]);
      ctx.imageSmoothingEnabled = false;
      ctx.drawImage(this.image, x0, y0, x1 - x0, y1 - y0);
    }
    if (this.bounds) {
      const [x0, y0] = view.mapToScreen(this.bounds[0], this.bounds[3]);
      const [x1, y1] = view.mapToScreen(this.bounds[2], this.bounds[1]);
      ctx.strokeStyle = COLOURS.outline;
      ctx.lineWidth = 1;
      ctx.strokeRect(x0, y0, x1 - x0, y1 - y0);
    }
  }
}

function polyline(ctx, view, points) {
  ctx.beginPath();
  points.forEach(([x, y], i) => {
    const [sx, sy] = view.mapToScreen(x, y);
    if (i === 0) ctx.moveTo(sx, sy); else ctx.lineTo(sx, sy);
  });
  ctx.stroke();
}

function disc(ctx, sx, sy, radius, fill, stroke, width) {
  ctx.beginPath();
  ctx.arc(sx, sy, radius, 0, 2 * Math.PI);
  ctx.fillStyle = fill;
  ctx.fill();
  ctx.lineWidth = width;
  ctx.strokeStyle = stroke;
  ctx.stroke();
}

// The routes other than the optimum, each in its own lighter colour, under the route.
export class AlternativesLayer {
  constructor() { this.paths = []; }

  draw(ctx, view) {
    ctx.lineJoin = 'round';
    ctx.lineCap = 'round';
    ctx.setLineDash([]);
    this.paths.forEach((path, i) => {
      ctx.strokeStyle = 'rgba(255, 255, 255, 0.8)';
      ctx.lineWidth = 5;
      polyline(ctx, view, path);
      ctx.strokeStyle = COLOURS.alternatives[i % COLOURS.alternatives.length];
      ctx.lineWidth = 2.5;
      polyline(ctx, view, path);
    });
  }
}

// What one time step reaches: a GeoJSON (Multi)Polygon in the raster's CRS, filled
// (even-odd, so holes stay open) and outlined.
export class ReachLayer {
  constructor() { this.geometry = null; }

  draw(ctx, view) {
    if (!this.geometry) return;
    const polygons = this.geometry.type === 'Polygon' ? [this.geometry.coordinates]
      : this.geometry.coordinates;
    ctx.beginPath();
    for (const rings of polygons) {
      for (const ring of rings) {
        ring.forEach(([x, y], i) => {
          const [sx, sy] = view.mapToScreen(x, y);
          if (i === 0) ctx.moveTo(sx, sy); else ctx.lineTo(sx, sy);
        });
        ctx.closePath();
      }
    }
    ctx.fillStyle = COLOURS.reachFill;
    ctx.fill('evenodd');
    ctx.setLineDash([]);
    ctx.lineJoin = 'round';
    ctx.strokeStyle = 'rgba(255, 255, 255, 0.9)'; // a halo: legible on dark and light
    ctx.lineWidth = 4.5;
    ctx.stroke();
    ctx.strokeStyle = COLOURS.reachLine;
    ctx.lineWidth = 2;
    ctx.stroke();
  }
}

// A scenario's obstacles: the box of the cells each one changed (the preview of the
// scenario shows the cells themselves), dashed so the terrain stays legible.
export class ObstaclesLayer {
  constructor() { this.boxes = []; }

  draw(ctx, view) {
    ctx.save();
    ctx.setLineDash([6, 4]);
    for (const [x0, y0, x1, y1] of this.boxes) {
      const [sx0, sy0] = view.mapToScreen(x0, y1);
      const [sx1, sy1] = view.mapToScreen(x1, y0);
      ctx.strokeStyle = 'rgba(255, 255, 255, 0.9)';
      ctx.lineWidth = 4;
      ctx.strokeRect(sx0, sy0, sx1 - sx0, sy1 - sy0);
      ctx.strokeStyle = COLOURS.obstacle;
      ctx.lineWidth = 2;
      ctx.strokeRect(sx0, sy0, sx1 - sx0, sy1 - sy0);
    }
    ctx.restore();
  }
}

// The route, its way points, the straight line, the point one time step reaches.
export class RouteLayer {
  constructor() { this.clear(); }

  clear() {
    this.start = null;
    this.destination = null;
    this.path = null;
    this.waypoints = null;
    this.straight = false;
    this.reached = null;
    this.blocked = null;
  }

  draw(ctx, view) {
    ctx.lineJoin = 'round';
    ctx.lineCap = 'round';
    if (this.path && this.path.length > 1) {
      ctx.setLineDash([]);
      ctx.strokeStyle = 'white';
      ctx.lineWidth = 7;
      polyline(ctx, view, this.path);
      ctx.strokeStyle = COLOURS.route;
      ctx.lineWidth = 3;
      polyline(ctx, view, this.path);
    }
    if (this.straight && this.start && this.destination) {
      ctx.setLineDash([8, 6]);
      ctx.strokeStyle = COLOURS.ink;
      ctx.lineWidth = 2;
      polyline(ctx, view, [this.start, this.destination]);
      ctx.setLineDash([]);
    }
    const k = markerScale(view);
    for (const [x, y] of (this.waypoints || []).slice(1, -1)) {
      const [sx, sy] = view.mapToScreen(x, y);
      disc(ctx, sx, sy, 3 * k, COLOURS.waypointFill, COLOURS.waypointLine, 1.25);
    }
    if (this.blocked) {
      const [sx, sy] = view.mapToScreen(this.blocked.x, this.blocked.y);
      ctx.strokeStyle = COLOURS.destination;
      ctx.lineWidth = 3;
      ctx.beginPath();
      ctx.moveTo(sx - 6, sy - 6); ctx.lineTo(sx + 6, sy + 6);
      ctx.moveTo(sx + 6, sy - 6); ctx.lineTo(sx - 6, sy + 6);
      ctx.stroke();
    }
    if (this.reached) {
      const [sx, sy] = view.mapToScreen(...this.reached);
      disc(ctx, sx, sy, 5 * k, '#111', 'white', 2);
    }
    if (this.destination) {
      const [sx, sy] = view.mapToScreen(...this.destination);
      const half = 7 * k;
      ctx.fillStyle = COLOURS.destination;
      ctx.strokeStyle = 'white';
      ctx.lineWidth = 2;
      ctx.fillRect(sx - half, sy - half, 2 * half, 2 * half);
      ctx.strokeRect(sx - half, sy - half, 2 * half, 2 * half);
    }
    if (this.start) {
      const [sx, sy] = view.mapToScreen(...this.start);
      disc(ctx, sx, sy, 8 * k, COLOURS.start, 'white', 2);
    }
  }
}

// A round length (1, 2 or 5 x 10^k map units) of about 120 pixels, bottom right; only
// once a raster is shown (before that the map has no units).
export class ScaleLayer {
  constructor() { this.visible = false; }

  draw(ctx, view) {
    if (!this.visible) return;
    const want = view.mpp * 120;
    const power = 10 ** Math.floor(Math.log10(want));
    const length = [5, 2, 1].map((k) => k * power).find((v) => v <= want);
    const px = length / view.mpp;
    const label = length >= 1000 ? `${length / 1000} km` : `${length} m`;
    const right = view.width - 14;
    const bottom = view.height - 14;
    ctx.fillStyle = 'rgba(255, 255, 255, 0.85)';
    ctx.fillRect(right - px - 8, bottom - 26, px + 16, 32);
    ctx.fillStyle = COLOURS.ink;
    ctx.fillRect(right - px, bottom - 2, px, 4);
    ctx.fillRect(right - px, bottom - 7, 2, 9);
    ctx.fillRect(right - 2, bottom - 7, 2, 9);
    ctx.font = '12px system-ui, sans-serif';
    ctx.textAlign = 'center';
    ctx.fillText(label, right - px / 2, bottom - 10);
  }
}
