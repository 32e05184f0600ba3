/* urwpg-jax replay viewer: draws one recorded match from the data inlined in the page (no network).
 *
 * Data: the JSON element #urwpg-data holds {meta, scene, events, arrays}; every array is
 * {dtype, shape, b64} (little-endian typed-array bytes in base64; see urwpg_jax/viewer/__init__.py).
 * Coordinates are pool millimetres (+X right, +Z down, as the original's screen). Row c = state after cycle c.
 * window.urwpg exposes the state and a few functions for tests and the console.
 */
(function () {
  "use strict";
  const T0 = performance.now();
  const DATA = JSON.parse(document.getElementById("urwpg-data").textContent);
  const META = DATA.meta, SCENE = DATA.scene, EVENTS = DATA.events || [];
  const SPEEDS = [0.25, 0.5, 1, 2, 4, 8, 16];
  const PERIODS = {0: "", 1: "extra time", 2: "penalty kicks", 3: "clutch shot", 4: "shootout"};
  const CONTACT_BITS = {FISH_BALL: 1, FISH_FISH: 2, FISH_POOL: 4, FISH_OBSTACLE: 8};
  const EVENT_STYLE = {
    goal: {colour: "#1a9a3a", label: "goal"}, foul: {colour: "#d0342c", label: "foul"},
    dead_ball: {colour: "#7a4fd0", label: "dead ball"}, exchange: {colour: "#2a6fd6", label: "half-court exchange"},
    period: {colour: "#0b7f86", label: "period"}, full_time: {colour: "#222222", label: "full time"},
    ball_stop: {colour: "#ff4f9a", label: "fresh-contact ball stop (quirk)"},
    wall_jump: {colour: "#ff8c1a", label: "wall position jump (quirk)"},
  };
  const QUIRK_SHOW_CYCLES = 8; // a quirk stays marked on the field this many cycles after it fires

  // ------------------------------------------------------------------------------------------- data
  function decode(a) {
    const bin = atob(a.b64);
    const n = bin.length, bytes = new Uint8Array(n);
    for (let i = 0; i < n; i++) bytes[i] = bin.charCodeAt(i);
    const buf = bytes.buffer;
    switch (a.dtype) {
      case "f32": return new Float32Array(buf);
      case "i32": return new Int32Array(buf);
      case "i8": return new Int8Array(buf);
      case "u8": return bytes;
      default: throw new Error("unknown dtype " + a.dtype);
    }
  }
  const A = {};
  for (const [name, a] of Object.entries(DATA.arrays)) A[name] = decode(a);
  const ROWS = META.cycles + 1, F = META.fish_per_team, S = META.num_slots, N = S * F;
  const M = META.num_balls, DT = META.ms_per_cycle / 1000;
  const G = META.fish_geometry;
  const has = (name) => Object.prototype.hasOwnProperty.call(A, name);

  // ------------------------------------------------------------------------------------- fish shape
  /* The part polygons of RoboFish.CalculateFishPostion (urwpg_jax/shapes.py), in double precision: body (5),
   * left pectoral, right pectoral, tail1..3 (4 each), left and right caudal fins (3 each). */
  function fishShape(px, pz, theta, a0, a1, a2) {
    const bl = G.body_length, bw = G.body_width, hl = G.head_length;
    const [t1, t2, t3] = G.tail_joint_lengths;
    const hs = Math.sin(theta) / 2, hc = Math.cos(theta) / 2;
    const blhc = bl * hc, blhs = bl * hs, bwhs = bw * hs, bwhc = bw * hc;
    const p2x = px + blhc, p2z = pz + blhs;
    const p1 = [p2x + bwhs, p2z - bwhc], p3 = [p2x - bwhs, p2z + bwhc];
    const p4 = [px - bwhs, pz + bwhc], p8 = [px + bwhs, pz - bwhc];
    const p6x = px - blhc, p6z = pz - blhs;
    const p5 = [p6x - bwhs, p6z + bwhc], p7 = [p6x + bwhs, p6z - bwhc];
    const p11 = [(p1[0] + p8[0]) / 2, (p1[1] + p8[1]) / 2], p12 = [(p3[0] + p4[0]) / 2, (p3[1] + p4[1]) / 2];
    const p13 = [(p4[0] * 5 + p5[0]) / 6, (p4[1] * 5 + p5[1]) / 6];
    const p14 = [(p8[0] * 5 + p7[0]) / 6, (p8[1] * 5 + p7[1]) / 6];
    const th1 = theta + a0, th2 = theta + a1, th3 = theta + a2;
    const p21 = [px - blhc, pz - blhs];
    const p22 = [p21[0] - Math.cos(th1) * t1, p21[1] - Math.sin(th1) * t1];
    const p23 = [p22[0] - Math.cos(th2) * t2, p22[1] - Math.sin(th2) * t2];
    const xt3 = Math.cos(th3) * t3, zt3 = Math.sin(th3) * t3;
    const p24 = [p23[0] - xt3, p23[1] - zt3];
    const hw = [t1 * 0.29568 * 0.9, t1 * 0.274176 * 0.8, t2 * 0.25704 * 0.9, t2 * 0.2142 * 0.7,
                t3 * 0.12852 * 0.9, t3 * 0.12852 * 0.7];
    const off = (q, k, h, a) => {
      const ang = a + theta - Math.PI / 2, w = hw[2 * k + h];
      const ox = w * Math.cos(ang), oz = w * Math.sin(ang);
      return [[q[0] + ox, q[1] + oz], [q[0] - ox, q[1] - oz]];
    };
    const [p411, p412] = off(p21, 0, 0, a0), [p413, p414] = off(p22, 0, 1, a0);
    const [p421, p422] = off(p22, 1, 0, a1), [p423, p424] = off(p23, 1, 1, a1);
    const [p431, p432] = off(p23, 2, 0, a2), [p433, p434] = off(p24, 2, 1, a2);
    const lfc1 = [p14[0] + 100 * hs, p14[1] - 100 * hc], lfc2 = [p7[0] + 50 * hs, p7[1] - 50 * hc];
    const rfc1 = [p13[0] - 100 * hs, p13[1] + 100 * hc], rfc2 = [p5[0] - 50 * hs, p5[1] + 50 * hc];
    const ahead = [p2x + hl * 2 * hc, p2z + hl * 2 * hs];
    let ta = theta + a2;
    if (ta < -Math.PI) ta += 2 * Math.PI; else if (ta > Math.PI) ta -= 2 * Math.PI;
    const scale = Math.abs(Math.cos(ta)), hst = Math.sin(ta) / 2 * scale, hct = Math.cos(ta) / 2 * scale;
    const mirrored = Math.abs(ta) > Math.PI / 2;
    const d3 = mirrored ? 100 : 70, d4 = mirrored ? 70 : 100;
    const ax3 = [p23[0] - xt3 * 1.8, p23[1] - zt3 * 1.8], ax4 = [p23[0] - xt3 * 2.0, p23[1] - zt3 * 2.0];
    const ax3s = mirrored ? ax4 : ax3, ax4s = mirrored ? ax3 : ax4;
    const finLeft = [ax4s[0] + d4 * hst, ax4s[1] - d4 * hct], finRight = [ax3s[0] - d3 * hst, ax3s[1] + d3 * hct];
    const finMid = [ax3[0] + 30 * hs, ax3[1] - 20 * hc];
    const lp0 = [(lfc1[0] + lfc2[0]) / 2, (lfc1[1] + lfc2[1]) / 2], lp1 = [(p14[0] + lfc2[0]) / 2, (p14[1] + lfc1[1]) / 2];
    const rp0 = [(rfc1[0] + rfc2[0]) / 2, (rfc1[1] + rfc2[1]) / 2], rp1 = [(p13[0] + rfc2[0]) / 2, (p13[1] + rfc1[1]) / 2];
    return {
      parts: [[p1, ahead, p3, p5, p7], [lp0, lp1, p14, p11], [rp0, rp1, p13, p12], [p412, p411, p413, p414],
              [p422, p421, p423, p424], [p432, p431, p433, p434], [finLeft, finMid, p434], [finRight, finMid, p433]],
      hull: [ahead, p1, lp0, finLeft, finRight, rp0, p3],
    };
  }

  // ------------------------------------------------------------------------------------ viewport
  /* The drawn region [mm]: the field, widened to every recorded fish (+ its collision radius), ball and
   * obstacle, but at most 1.5x the field's half sizes; then a margin of 3 % of the larger side. The same rule is
   * urwpg_jax.viewer.viewport (the tests map pixels with it). */
  function computeViewport() {
    const hx = SCENE.field.length_x / 2, hz = SCENE.field.length_z / 2;
    let x0 = -hx, x1 = hx, z0 = -hz, z1 = hz;
    const grow = (x, z, r) => { x0 = Math.min(x0, x - r); x1 = Math.max(x1, x + r); z0 = Math.min(z0, z - r); z1 = Math.max(z1, z + r); };
    const rr = (G.body_length + G.tail_joint_lengths.reduce((a, b) => a + b, 0)) >> 1;
    const fp = A.fish_pos;
    for (let i = 0; i < fp.length; i += 2) grow(fp[i], fp[i + 1], rr);
    const bp = A.ball_pos;
    for (let i = 0; i < bp.length; i += 2) grow(bp[i], bp[i + 1], SCENE.balls[(i >> 1) % M].radius);
    for (const o of SCENE.rect_obstacles) for (const [x, z] of o.vertices) grow(x, z, 0);
    for (const o of SCENE.round_obstacles) grow(o.center[0], o.center[1], o.radius);
    x0 = Math.max(x0, -1.5 * hx); x1 = Math.min(x1, 1.5 * hx); z0 = Math.max(z0, -1.5 * hz); z1 = Math.min(z1, 1.5 * hz);
    const pad = 0.03 * Math.max(x1 - x0, z1 - z0);
    return {x0: x0 - pad, x1: x1 + pad, z0: z0 - pad, z1: z1 + pad};
  }
  const VIEW = computeViewport();

  // ------------------------------------------------------------------------------------------ state
  const st = {cycle: 0, frac: 0, playing: false, speed: 1, trails: false, quirks: true, selected: 0, ball: 0,
              lastT: null, frames: 0, frameMs: 0, maxFrameMs: 0};
  const $ = (id) => document.getElementById(id);
  const field = $("field"), ctx = field.getContext("2d");
  const background = document.createElement("canvas");
  let scale = 1, offX = 0, offY = 0, cssW = 0, cssH = 0;

  function mmToPx(x, z) { return [offX + (x - VIEW.x0) * scale, offY + (z - VIEW.z0) * scale]; }

  function layout() {
    const box = $("stage");
    const w = Math.max(200, box.clientWidth), hMax = Math.max(150, window.innerHeight - $("controls").offsetHeight
      - $("scoreboard").offsetHeight - 24);
    const vw = VIEW.x1 - VIEW.x0, vh = VIEW.z1 - VIEW.z0;
    $("main").style.height = (hMax + 8) + "px"; // + its top padding; the side panel scrolls within it
    scale = Math.min(w / vw, hMax / vh);
    cssW = Math.floor(vw * scale); cssH = Math.floor(vh * scale);
    offX = (cssW - vw * scale) / 2; offY = (cssH - vh * scale) / 2;
    const dpr = window.devicePixelRatio || 1;
    for (const c of [field, background]) { c.width = Math.round(cssW * dpr); c.height = Math.round(cssH * dpr); }
    field.style.width = cssW + "px"; field.style.height = cssH + "px";
    drawBackground(dpr);
    drawMarkers();
    draw();
  }

  // ------------------------------------------------------------------------------------- drawing
  function poly(c, pts) {
    c.beginPath();
    pts.forEach(([x, z], k) => { const [u, v] = mmToPx(x, z); if (k) c.lineTo(u, v); else c.moveTo(u, v); });
    c.closePath();
  }
  function circle(c, x, z, r) { const [u, v] = mmToPx(x, z); c.beginPath(); c.arc(u, v, r * scale, 0, 2 * Math.PI); }
  function label(c, text, x, z, colour) {
    const [u, v] = mmToPx(x, z);
    c.font = "bold 11px " + FONT; c.textAlign = "center";
    c.lineWidth = 3; c.strokeStyle = "rgba(255,255,255,0.85)"; c.strokeText(text, u, v); // a halo, legible on fish
    c.fillStyle = colour || "#333"; c.fillText(text, u, v);
  }
  const FONT = getComputedStyle(document.body).fontFamily || "sans-serif";

  function drawBackground(dpr) {
    const c = background.getContext("2d");
    c.setTransform(dpr, 0, 0, dpr, 0, 0);
    c.fillStyle = "#e9eef2"; c.fillRect(0, 0, cssW, cssH);
    const f = SCENE.field, hx = f.length_x / 2, hz = f.length_z / 2;
    poly(c, [[-hx, -hz], [hx, -hz], [hx, hz], [-hx, hz]]);
    c.fillStyle = "#bfe3f2"; c.fill(); c.lineWidth = 2; c.strokeStyle = "#1d3b52"; c.stroke();
    if (f.center_circle_radius !== undefined) {
      c.strokeStyle = "#ffffff"; c.lineWidth = 1.2;
      c.beginPath(); const [u0, v0] = mmToPx(0, -hz), [u1, v1] = mmToPx(0, hz); c.moveTo(u0, v0); c.lineTo(u1, v1); c.stroke();
      circle(c, 0, 0, f.center_circle_radius); c.stroke();
    }
    for (const ch of SCENE.channels) { poly(c, ch.vertices); c.fillStyle = ch.color; c.globalAlpha = 0.55; c.fill(); c.globalAlpha = 1; c.strokeStyle = "#55788a"; c.lineWidth = 1; c.stroke(); }
    for (const z of SCENE.zones) {
      if (z.kind === "circle") circle(c, z.center[0], z.center[1], z.radius); else poly(c, z.vertices);
      c.fillStyle = z.color; c.globalAlpha = 0.45; c.fill(); c.globalAlpha = 1;
      c.setLineDash([5, 4]); c.strokeStyle = "#8a5a5a"; c.lineWidth = 1; c.stroke(); c.setLineDash([]);
    }
    for (const b of f.goal_blocks) { poly(c, b); c.fillStyle = "#5a6a78"; c.fill(); c.strokeStyle = "#26323c"; c.lineWidth = 1; c.stroke(); }
    for (const o of SCENE.rect_obstacles) { poly(c, o.vertices); c.fillStyle = o.color; c.fill(); c.strokeStyle = "#3f2f1c"; c.stroke(); }
    for (const o of SCENE.round_obstacles) { circle(c, o.center[0], o.center[1], o.radius); c.fillStyle = o.color; c.fill(); c.strokeStyle = "#3f2f1c"; c.stroke(); }
  }

  function shade(hex, k) {
    const n = parseInt(hex.slice(1), 16);
    const r = Math.round(((n >> 16) & 255) * k), g = Math.round(((n >> 8) & 255) * k), b = Math.round((n & 255) * k);
    return "rgb(" + r + "," + g + "," + b + ")";
  }
  const TEAM_COLOURS = SCENE.teams.map((t) => t.color);
  const TAIL_COLOURS = TEAM_COLOURS.map((c) => shade(c, 0.75));

  function wrap(a) { while (a > Math.PI) a -= 2 * Math.PI; while (a < -Math.PI) a += 2 * Math.PI; return a; }
  /* Pose of fish i at (row r, fraction t towards r+1); no interpolation across a re-placement. */
  function pose(i, r, t) {
    const fp = A.fish_pos, th = A.fish_theta, tl = A.fish_tail;
    let x = fp[(r * N + i) * 2], z = fp[(r * N + i) * 2 + 1], h = th[r * N + i];
    let a0 = tl[(r * N + i) * 3], a1 = tl[(r * N + i) * 3 + 1], a2 = tl[(r * N + i) * 3 + 2];
    if (t > 0 && r + 1 < ROWS) {
      const q = r + 1, x2 = fp[(q * N + i) * 2], z2 = fp[(q * N + i) * 2 + 1];
      if (Math.hypot(x2 - x, z2 - z) < 200) {
        x += (x2 - x) * t; z += (z2 - z) * t; h += wrap(th[q * N + i] - h) * t;
        a0 += (tl[(q * N + i) * 3] - a0) * t; a1 += (tl[(q * N + i) * 3 + 1] - a1) * t; a2 += (tl[(q * N + i) * 3 + 2] - a2) * t;
      }
    }
    return [x, z, h, a0, a1, a2];
  }
  function ballPos(m, r, t) {
    const bp = A.ball_pos;
    let x = bp[(r * M + m) * 2], z = bp[(r * M + m) * 2 + 1];
    if (t > 0 && r + 1 < ROWS) {
      const x2 = bp[((r + 1) * M + m) * 2], z2 = bp[((r + 1) * M + m) * 2 + 1];
      if (Math.hypot(x2 - x, z2 - z) < 200) { x += (x2 - x) * t; z += (z2 - z) * t; }
    }
    return [x, z];
  }

  function drawTrails(r) {
    const k0 = Math.max(0, r - 50);
    ctx.lineWidth = 1.5;
    for (let i = 0; i < N; i++) {
      ctx.strokeStyle = TEAM_COLOURS[Math.floor(i / F)]; ctx.globalAlpha = 0.55; ctx.beginPath();
      for (let k = k0; k <= r; k++) {
        const [u, v] = mmToPx(A.fish_pos[(k * N + i) * 2], A.fish_pos[(k * N + i) * 2 + 1]);
        if (k === k0) ctx.moveTo(u, v); else ctx.lineTo(u, v);
      }
      ctx.stroke();
    }
    ctx.strokeStyle = "#c2185b"; ctx.setLineDash([3, 3]);
    for (let m = 0; m < M; m++) {
      ctx.beginPath();
      for (let k = k0; k <= r; k++) {
        const [u, v] = mmToPx(A.ball_pos[(k * M + m) * 2], A.ball_pos[(k * M + m) * 2 + 1]);
        if (k === k0) ctx.moveTo(u, v); else ctx.lineTo(u, v);
      }
      ctx.stroke();
    }
    ctx.setLineDash([]); ctx.globalAlpha = 1;
  }

  function drawQuirks(r) {
    const latest = new Map(); // the most recent quirk of each fish / ball that is still shown
    for (const e of EVENTS_BY_KIND.quirk) {
      if (e.cycle > r || e.cycle + QUIRK_SHOW_CYCLES <= r) continue;
      latest.set(e.kind === "ball_stop" ? "b" + e.ball : "f" + e.fish, e);
    }
    for (const e of latest.values()) {
      const fade = 1 - (r - e.cycle) / QUIRK_SHOW_CYCLES;
      ctx.globalAlpha = 0.35 + 0.65 * fade;
      if (e.kind === "ball_stop") {
        const x = A.ball_pos[(e.cycle * M + e.ball) * 2], z = A.ball_pos[(e.cycle * M + e.ball) * 2 + 1];
        circle(ctx, x, z, SCENE.balls[e.ball].radius + 45); ctx.strokeStyle = EVENT_STYLE.ball_stop.colour;
        ctx.lineWidth = 3; ctx.setLineDash([6, 4]); ctx.stroke(); ctx.setLineDash([]);
        label(ctx, "ball stop", x, z - SCENE.balls[e.ball].radius - 60, "#b0105a");
      } else if (e.kind === "wall_jump") {
        const i = e.fish, p = e.cycle - 1;
        const [u0, v0] = mmToPx(A.fish_pos[(p * N + i) * 2], A.fish_pos[(p * N + i) * 2 + 1]);
        const [u1, v1] = mmToPx(A.fish_pos[(e.cycle * N + i) * 2], A.fish_pos[(e.cycle * N + i) * 2 + 1]);
        ctx.strokeStyle = EVENT_STYLE.wall_jump.colour; ctx.lineWidth = 3;
        ctx.beginPath(); ctx.arc(u1, v1, 14, 0, 2 * Math.PI); ctx.stroke();
        ctx.beginPath(); ctx.moveTo(u0, v0); ctx.lineTo(u1, v1); ctx.stroke();
        label(ctx, "jump " + e.mm + " mm", A.fish_pos[(e.cycle * N + i) * 2], A.fish_pos[(e.cycle * N + i) * 2 + 1] - 120, "#a04c00");
      }
    }
    ctx.globalAlpha = 1;
  }

  function draw() {
    const t0 = performance.now();
    const dpr = window.devicePixelRatio || 1;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.drawImage(background, 0, 0);
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    const r = st.cycle, t = st.playing ? st.frac : 0;
    if (st.trails) drawTrails(r);
    for (let i = 0; i < N; i++) {
      const [x, z, h, a0, a1, a2] = pose(i, r, t);
      const shp = fishShape(x, z, h, a0, a1, a2), s = Math.floor(i / F);
      shp.parts.forEach((pts, p) => {
        poly(ctx, pts); ctx.fillStyle = p < 3 ? TEAM_COLOURS[s] : TAIL_COLOURS[s]; ctx.fill();
        ctx.lineWidth = 0.6; ctx.strokeStyle = "#222222"; ctx.stroke();
      });
      if (i === st.selected) { poly(ctx, shp.hull); ctx.lineWidth = 2.5; ctx.strokeStyle = "#000000"; ctx.setLineDash([4, 3]); ctx.stroke(); ctx.setLineDash([]); }
      const [u, v] = mmToPx(x - Math.cos(h) * G.body_length * 0.35, z - Math.sin(h) * G.body_length * 0.35);
      ctx.fillStyle = "#000"; ctx.font = "bold 10px " + FONT; ctx.textAlign = "center"; ctx.textBaseline = "middle";
      ctx.fillText(String(i % F), u, v);
    }
    ctx.textBaseline = "alphabetic";
    for (let m = 0; m < M; m++) {
      const [x, z] = ballPos(m, r, t);
      circle(ctx, x, z, SCENE.balls[m].radius); ctx.fillStyle = SCENE.balls[m].color; ctx.fill();
      ctx.lineWidth = 1; ctx.strokeStyle = "#7a1f4a"; ctx.stroke();
    }
    if (st.quirks) drawQuirks(r);
    updateHud();
    const ms = performance.now() - t0;
    st.frames++; st.frameMs += ms; st.maxFrameMs = Math.max(st.maxFrameMs, ms);
  }

  // -------------------------------------------------------------------------------------- HUD, panel
  function clock(r) {
    const s = Math.max(0, A.remaining[r]) * META.ms_per_cycle / 1000 | 0;
    return String(s / 60 | 0).padStart(2, "0") + ":" + String(s % 60).padStart(2, "0");
  }
  const fmt = (v, d) => (v === undefined || v === null || Number.isNaN(v)) ? "—" : Number(v).toFixed(d === undefined ? 1 : d);
  const deg = (r) => fmt(r * 180 / Math.PI, 1) + "°";

  function updateHud() {
    const r = st.cycle;
    $("cycle").textContent = "cycle " + r + " / " + META.cycles;
    $("cycle").dataset.cycle = String(r);
    $("scrub").value = String(r);
    $("clock").textContent = clock(r);
    const per = A.period[r];
    $("period").textContent = (PERIODS[per] !== undefined ? PERIODS[per] : "period " + per) + (A.done[r] ? "  full time" : "");
    for (let s = 0; s < S; s++) {
      $("score" + s).textContent = String(A.scores[r * S + s]);
      const side = S === 2 ? (((s === 0) !== !!A.exchanged[r]) ? "L" : "R") : "";
      $("side" + s).textContent = side;
    }
    updatePanel(r);
  }

  function gearText(name, i, r) {
    if (!has(name)) return "not recorded";
    const v = A[name][(r * N + i) * 2], t = A[name][(r * N + i) * 2 + 1];
    return v < 0 ? "none issued" : "V" + v + " / T" + t;
  }
  function contactText(i, r) {
    if (!has("fish_contact")) return "not recorded";
    const bits = A.fish_contact[r * N + i], known = META.contacts_known || [];
    const on = known.filter((k) => bits & CONTACT_BITS[k]);
    return on.length ? on.join(", ") : "none (" + known.join(", ") + " recorded)";
  }
  function updatePanel(r) {
    const i = st.selected, s = Math.floor(i / F), j = i % F;
    const x = A.fish_pos[(r * N + i) * 2], z = A.fish_pos[(r * N + i) * 2 + 1];
    const rows = [
      ["fish", SCENE.teams[s].name + " · fish " + j + " (index " + i + ")"],
      ["position", fmt(x) + ", " + fmt(z) + " mm"],
      ["heading", deg(A.fish_theta[r * N + i])],
      ["speed V", has("fish_v") ? fmt(A.fish_v[r * N + i], 2) + " mm/s" : "not recorded"],
      ["VDir", has("fish_vdir") ? deg(A.fish_vdir[r * N + i]) : "not recorded"],
      ["ω", has("fish_omega") ? fmt(A.fish_omega[r * N + i], 3) + " rad/s" : "not recorded"],
      ["gears in force", gearText("fish_gear", i, r)],
      ["gears decided", gearText("fish_target", i, r)],
      ["decision issued", gearText("fish_decision", i, r)],
      ["contacts", contactText(i, r)],
      ["foul", has("foul_flag") ? (A.foul_flag[r * N + i] ? "FOUL" + A.foul_flag[r * N + i] : "none") : "not recorded"],
    ];
    for (let m = 0; m < M; m++) {
      const bx = A.ball_pos[(r * M + m) * 2], bz = A.ball_pos[(r * M + m) * 2 + 1];
      rows.push(["ball " + m, fmt(bx) + ", " + fmt(bz) + " mm"]);
      rows.push(["ball " + m + " V", (has("ball_v") ? fmt(A.ball_v[r * M + m], 2) + " mm/s" : "not recorded")
        + (has("ball_vdir") ? " @ " + deg(A.ball_vdir[r * M + m]) : "")]);
    }
    $("fishinfo").innerHTML = rows.map(([k, v]) => "<tr><th>" + esc(k) + "</th><td>" + esc(v) + "</td></tr>").join("");
    const now = EVENTS.filter((e) => e.cycle === r);
    $("now").textContent = now.length ? now.map(describe).join(" · ") : "";
  }
  function esc(s) { return String(s).replace(/[&<>"]/g, (c) => ({"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;"}[c])); }
  function describe(e) {
    const team = (s) => (s !== undefined && SCENE.teams[s]) ? SCENE.teams[s].name : "";
    switch (e.kind) {
      case "goal": return "goal " + team(e.slot) + " (" + e.score.join(":") + ")";
      case "foul": return "foul" + (e.type ? e.type : "") + " " + team(e.slot) + (e.fish !== undefined ? " fish " + (e.fish % F) : "");
      case "dead_ball": return "dead ball";
      case "exchange": return "half-court exchange";
      case "period": return "period: " + (PERIODS[e.period] || e.period) + " (" + e.total_seconds + " s)";
      case "full_time": return "full time";
      case "ball_stop": return "ball stop: fresh contact (fish " + e.fish.join(", ") + ")";
      case "wall_jump": return "wall jump " + team(e.slot) + " fish " + (e.fish % F) + " " + e.mm + " mm (" + e.wall + ")";
      default: return e.kind;
    }
  }

  // ------------------------------------------------------------------------------------ timeline
  const EVENTS_BY_KIND = {quirk: EVENTS.filter((e) => e.kind === "ball_stop" || e.kind === "wall_jump")};
  function drawMarkers() {
    const c = $("markers"), w = $("scrub").clientWidth || cssW, h = 16, dpr = window.devicePixelRatio || 1;
    c.width = Math.round(w * dpr); c.height = Math.round(h * dpr); c.style.width = w + "px"; c.style.height = h + "px";
    const g = c.getContext("2d");
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.fillStyle = "#f4f6f8"; g.fillRect(0, 0, w, h);
    const pad = 8; // the range input's thumb half-width, so a tick lies under the thumb at that cycle
    for (const e of EVENTS) {
      const u = pad + (w - 2 * pad) * e.cycle / Math.max(1, META.cycles);
      const quirk = e.kind === "ball_stop" || e.kind === "wall_jump";
      if (quirk && !st.quirks) continue;
      g.fillStyle = (EVENT_STYLE[e.kind] || {colour: "#555"}).colour;
      g.fillRect(Math.round(u) - 1, quirk ? 9 : 0, quirk ? 2 : 3, quirk ? 7 : 9);
    }
  }
  function nearestEvent(cycle, dir) {
    const list = EVENTS.filter((e) => st.quirks || !(e.kind === "ball_stop" || e.kind === "wall_jump"));
    if (dir > 0) return list.find((e) => e.cycle > cycle);
    for (let k = list.length - 1; k >= 0; k--) if (list[k].cycle < cycle) return list[k];
    return undefined;
  }
  function buildEventList() {
    const ul = $("events");
    const shown = EVENTS.slice(0, 2000);
    ul.innerHTML = shown.map((e, k) => "<li data-k='" + k + "' data-kind='" + e.kind + "'><span class='dot' style='background:"
      + (EVENT_STYLE[e.kind] || {colour: "#555"}).colour + "'></span>" + e.cycle + " · " + esc(describe(e)) + "</li>").join("")
      + (EVENTS.length > shown.length ? "<li>… " + (EVENTS.length - shown.length) + " more</li>" : "");
    ul.addEventListener("click", (ev) => {
      const li = ev.target.closest("li[data-k]");
      if (li) { const e = shown[+li.dataset.k]; if (e.fish !== undefined && !Array.isArray(e.fish)) st.selected = e.fish; seek(e.cycle); }
    });
    const counts = {};
    for (const e of EVENTS) counts[e.kind] = (counts[e.kind] || 0) + 1;
    $("legend").innerHTML = Object.keys(EVENT_STYLE).filter((k) => counts[k]).map((k) => "<span><span class='dot' style='background:"
      + EVENT_STYLE[k].colour + "'></span>" + esc(EVENT_STYLE[k].label) + " (" + counts[k] + ")</span>").join(" ");
  }

  // ------------------------------------------------------------------------------------ controls
  function seek(c) { st.cycle = Math.max(0, Math.min(META.cycles, Math.round(c))); st.frac = 0; draw(); }
  function setPlaying(p) {
    st.playing = p && st.cycle < META.cycles; st.lastT = null; st.frac = 0;
    $("play").textContent = st.playing ? "‖ pause" : "▶ play";
    $("play").setAttribute("aria-pressed", String(st.playing));
    if (st.playing) requestAnimationFrame(tick); else draw();
  }
  function setSpeed(k) {
    const idx = Math.max(0, Math.min(SPEEDS.length - 1, k));
    st.speed = SPEEDS[idx]; $("speed").value = String(st.speed);
  }
  function tick(now) {
    if (!st.playing) return;
    if (st.lastT !== null) {
      const adv = (now - st.lastT) / 1000 / DT * st.speed + st.frac;
      const whole = Math.floor(adv);
      st.frac = adv - whole;
      st.cycle = Math.min(META.cycles, st.cycle + whole);
      if (st.cycle >= META.cycles) { st.cycle = META.cycles; st.playing = false; setPlaying(false); return; }
    }
    st.lastT = now;
    draw();
    requestAnimationFrame(tick);
  }
  function selectFish(i) { st.selected = ((i % N) + N) % N; $("fishsel").value = String(st.selected); draw(); }

  function initControls() {
    $("scrub").max = String(META.cycles);
    $("play").addEventListener("click", () => setPlaying(!st.playing));
    $("back").addEventListener("click", () => { setPlaying(false); seek(st.cycle - 1); });
    $("fwd").addEventListener("click", () => { setPlaying(false); seek(st.cycle + 1); });
    $("prevev").addEventListener("click", () => { const e = nearestEvent(st.cycle, -1); if (e) seek(e.cycle); });
    $("nextev").addEventListener("click", () => { const e = nearestEvent(st.cycle, 1); if (e) seek(e.cycle); });
    $("scrub").addEventListener("input", () => { st.frac = 0; st.cycle = +$("scrub").value; draw(); });
    $("speed").innerHTML = SPEEDS.map((s) => "<option value='" + s + "'>" + s + "×</option>").join("");
    $("speed").value = "1";
    $("speed").addEventListener("change", () => { st.speed = +$("speed").value; });
    $("trails").addEventListener("change", () => { st.trails = $("trails").checked; draw(); });
    $("quirks").addEventListener("change", () => { st.quirks = $("quirks").checked; drawMarkers(); draw(); });
    $("fishsel").innerHTML = Array.from({length: N}, (_, i) => "<option value='" + i + "'>" + esc(SCENE.teams[Math.floor(i / F)].name)
      + " · fish " + (i % F) + "</option>").join("");
    $("fishsel").addEventListener("change", () => selectFish(+$("fishsel").value));
    $("markers").addEventListener("click", (ev) => {
      const rect = $("markers").getBoundingClientRect(), pad = 8;
      const c = (ev.clientX - rect.left - pad) / (rect.width - 2 * pad) * META.cycles;
      let best = null;
      for (const e of EVENTS) if (best === null || Math.abs(e.cycle - c) < Math.abs(best.cycle - c)) best = e;
      seek(best && Math.abs(best.cycle - c) < META.cycles * 0.02 ? best.cycle : c);
    });
    field.addEventListener("click", (ev) => {
      const rect = field.getBoundingClientRect();
      const x = (ev.clientX - rect.left - offX) / scale + VIEW.x0, z = (ev.clientY - rect.top - offY) / scale + VIEW.z0;
      let best = -1, bd = Infinity;
      for (let i = 0; i < N; i++) {
        const d = Math.hypot(A.fish_pos[(st.cycle * N + i) * 2] - x, A.fish_pos[(st.cycle * N + i) * 2 + 1] - z);
        if (d < bd) { bd = d; best = i; }
      }
      if (best >= 0 && bd < 300) selectFish(best);
    });
    $("help").addEventListener("click", () => $("keys").classList.toggle("hidden"));
    document.addEventListener("keydown", (ev) => {
      if (ev.target && (ev.target.tagName === "SELECT" || ev.target.tagName === "INPUT") && ev.key !== " ") {
        if (ev.target.type !== "range" && ev.target.type !== "checkbox") return;
      }
      const k = ev.key, big = ev.shiftKey ? 10 : 1;
      let used = true;
      if (k === " " || k === "k") setPlaying(!st.playing);
      else if (k === "ArrowRight" || k === ".") { setPlaying(false); seek(st.cycle + big); }
      else if (k === "ArrowLeft" || k === ",") { setPlaying(false); seek(st.cycle - big); }
      else if (k === "Home") seek(0);
      else if (k === "End") seek(META.cycles);
      else if (k === "]" || k === "+" || k === "=") setSpeed(SPEEDS.indexOf(st.speed) + 1);
      else if (k === "[" || k === "-") setSpeed(SPEEDS.indexOf(st.speed) - 1);
      else if (k === "t") { $("trails").checked = !$("trails").checked; st.trails = $("trails").checked; draw(); }
      else if (k === "q") { $("quirks").checked = !$("quirks").checked; st.quirks = $("quirks").checked; drawMarkers(); draw(); }
      else if (k === "n") { const e = nearestEvent(st.cycle, 1); if (e) seek(e.cycle); }
      else if (k === "p") { const e = nearestEvent(st.cycle, -1); if (e) seek(e.cycle); }
      else if (k === "f") selectFish(st.selected + 1);
      else if (k === "F") selectFish(st.selected - 1);
      else if (k === "?") $("keys").classList.toggle("hidden");
      else used = false;
      if (used) ev.preventDefault();
    });
    window.addEventListener("resize", layout);
  }

  function initScoreboard() {
    const parts = [];
    for (let s = 0; s < S; s++) {
      parts.push("<span class='team' style='--team:" + SCENE.teams[s].color + "'><span class='swatch'></span><span class='name'>"
        + esc(SCENE.teams[s].name) + "</span> <span class='side' id='side" + s + "'></span> <b class='score' id='score" + s + "'>0</b></span>");
    }
    $("teams").innerHTML = parts.join("<span class='vs'>:</span>");
    const m = META;
    $("matchinfo").textContent = m.mission + " · " + m.strategies.join(" vs ") + " · seed " + (m.seed === null ? "—" : m.seed) + " · physics " + m.physics
      + (m.pose_noise ? " · pose noise" : "") + " · " + m.cycles + " cycles × " + m.ms_per_cycle + " ms";
    document.title = SCENE.teams.map((t) => t.name).join(" vs ") + " — urwpg replay";
  }

  initScoreboard();
  initControls();
  buildEventList();
  layout();
  window.urwpg = {
    meta: META, scene: SCENE, events: EVENTS, viewport: VIEW, fishShape: fishShape, mmToPx: mmToPx,
    cycle: () => st.cycle, seek: seek, play: () => setPlaying(true), pause: () => setPlaying(false),
    playing: () => st.playing, speed: () => st.speed, selected: () => st.selected, select: selectFish,
    frameStats: () => ({frames: st.frames, meanMs: st.frames ? st.frameMs / st.frames : 0, maxMs: st.maxFrameMs}),
    resetFrameStats: () => { st.frames = 0; st.frameMs = 0; st.maxFrameMs = 0; },
    loadMs: performance.now() - T0, readyAt: performance.now(), ready: true,
  };
  document.body.dataset.ready = "1";
  // the bars' heights settle once the fonts are in: fit the field to the window again
  document.fonts.ready.then(() => requestAnimationFrame(layout));
})();
