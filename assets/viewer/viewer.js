// gpu-reflect's relighting viewer: the estimated maps on the mesh under their lobe (Ward's or the coated GGX one),
// direct light with cast shadows, in WebGL2, with no library and no network.
//
// `gpu-reflect estimate` copies this file to OUT/viewer/viewer.js and writes OUT/viewer/data.js
// beside it (the mesh, the maps as half floats, the capture's cameras, lights and shots, photo
// previews). report.html holds <div id="gr-viewer" data-prefix="…"> and loads both scripts.
//
// The shading is the CPU renderer's direct light (src/cpu/shade_direct.rs): the texel under a
// pixel by the same rule (capture-format.md, nearest texel), the Ward BRDF as
// src/model/ward.rs writes it, a point light's 1/d² or a directional light's irradiance, lit only
// where both the shading and the geometric normal face the light and nothing is in between.
// tests/viewer.rs takes a screenshot in headless Chromium and compares it with that renderer.
//
// URL hash (for links and tests): #shot=K (index into the viewer's shot list), camera=NAME,
// light=INDEX, exposure=E (linear scale before the sRGB curve), mode=shaded|diffuse|specular|
// roughness|status, solo (the canvas alone at the page's top left, at the camera's pixel size).
(function () {
  'use strict';
  const root = document.getElementById('gr-viewer');
  if (!root) return;
  const prefix = root.dataset.prefix || '';
  const D = window.GPU_REFLECT_VIEWER;
  const say = (msg) => {
    const p = document.createElement('p');
    p.className = 'gr-note';
    p.textContent = msg;
    root.appendChild(p);
  };
  if (!D) return say('The viewer has no data: ' + prefix + 'viewer/data.js did not load.');
  if (D.skipped) return say(D.skipped);

  const hash = new URLSearchParams(location.hash.slice(1));
  const solo = hash.has('solo');

  // ---------------------------------------------------------------- data
  const buffer = (b64) => {
    const s = atob(b64);
    const u = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) u[i] = s.charCodeAt(i);
    return u.buffer;
  };
  const mesh = {
    position: new Float32Array(buffer(D.mesh.position)),
    normal: new Float32Array(buffer(D.mesh.normal)),
    uv: new Float32Array(buffer(D.mesh.uv)),
    index: new Uint32Array(buffer(D.mesh.index)),
  };
  const maps = {
    width: D.maps.width,
    height: D.maps.height,
    params: new Uint16Array(buffer(D.maps.params)), // ρd R, G, B, ρs per texel (half floats)
    extra: new Uint16Array(buffer(D.maps.extra)), // α, status per texel (half floats)
    // The shading normal per texel (x, y, z, 0; 0 where none), where the maps hold normal.exr.
    normals: D.maps.normals ? new Uint16Array(buffer(D.maps.normals)) : null,
  };
  const half = (h) => {
    const e = (h >> 10) & 31, m = h & 1023, s = h & 32768 ? -1 : 1;
    if (e === 0) return s * m * Math.pow(2, -24);
    if (e === 31) return m ? NaN : s * Infinity;
    return s * (1 + m / 1024) * Math.pow(2, e - 15);
  };
  const center = D.bounds.center, radius = D.bounds.radius;

  // ---------------------------------------------------------------- vectors
  const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
  const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
  const scale = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const norm = (a) => scale(a, 1 / Math.hypot(a[0], a[1], a[2]));
  // Rotation of v by angle t about the unit axis k (Rodrigues).
  const rotate = (v, k, t) => {
    const c = Math.cos(t), s = Math.sin(t);
    return add(add(scale(v, c), scale(cross(k, v), s)), scale(k, dot(k, v) * (1 - c)));
  };

  // A view: centre `origin`, OpenCV axes (x right, y down the image, z forward) in world
  // coordinates, pinhole intrinsics in pixels (COLMAP's convention) and the image size.
  // On the page a view is drawn at most MAX_SIDE pixels across (the camera's intrinsics scaled
  // with it); `solo` draws it at the camera's own size.
  const MAX_SIDE = 1024;
  const copyView = (c) => {
    const k = solo ? 1 : Math.min(1, MAX_SIDE / Math.max(c.width, c.height));
    return {
      origin: c.origin.slice(), x: c.x_axis.slice(), y: c.y_axis.slice(), z: c.forward.slice(),
      fx: c.fx * k, fy: c.fy * k, cx: c.cx * k, cy: c.cy * k,
      width: Math.max(1, Math.round(c.width * k)), height: Math.max(1, Math.round(c.height * k)),
    };
  };
  // Column-major world → clip matrix of a pinhole view: window x = fx·x/z + cx, the image's
  // row py at window y = H − (py + 0.5), depth near..far onto −1..1.
  const perspective = (v, near, far) => {
    const a = (far + near) / (far - near), b = (-2 * far * near) / (far - near);
    const p = [
      [(2 * v.fx) / v.width, 0, (2 * v.cx) / v.width - 1, 0],
      [0, (-2 * v.fy) / v.height, 1 - (2 * v.cy) / v.height, 0],
      [0, 0, a, b],
      [0, 0, 1, 0],
    ];
    return compose(p, v);
  };
  // Orthographic: x, y within ±half, depth near..far.
  const orthographic = (v, halfSize, near, far) => {
    const p = [
      [1 / halfSize, 0, 0, 0],
      [0, -1 / halfSize, 0, 0],
      [0, 0, 2 / (far - near), -(far + near) / (far - near)],
      [0, 0, 0, 1],
    ];
    return compose(p, v);
  };
  // P · [R | −R·origin] as a column-major Float32Array.
  const compose = (p, v) => {
    const rows = [v.x, v.y, v.z];
    const w = [
      [...rows[0], -dot(rows[0], v.origin)],
      [...rows[1], -dot(rows[1], v.origin)],
      [...rows[2], -dot(rows[2], v.origin)],
      [0, 0, 0, 1],
    ];
    const m = new Float32Array(16);
    for (let r = 0; r < 4; r++)
      for (let c = 0; c < 4; c++) {
        let s = 0;
        for (let k = 0; k < 4; k++) s += p[r][k] * w[k][c];
        m[c * 4 + r] = s;
      }
    return m;
  };
  // A view from `eye` toward `at`.
  const lookAt = (eye, at, size, fov) => {
    const z = norm(sub(at, eye));
    const helper = Math.abs(z[1]) < 0.9 ? [0, 1, 0] : [1, 0, 0];
    const x = norm(cross(z, helper));
    const y = cross(z, x);
    const f = size / 2 / Math.tan(fov / 2);
    return { origin: eye, x, y, z, fx: f, fy: f, cx: size / 2, cy: size / 2, width: size, height: size };
  };

  // ---------------------------------------------------------------- GL
  const canvas = document.createElement('canvas');
  const gl = canvas.getContext('webgl2', { antialias: false, preserveDrawingBuffer: true, alpha: false });
  if (!gl) return say('This browser gives no WebGL2 context, so the relighting viewer cannot run here.');

  const VS = `#version 300 es
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_nrm;
layout(location = 2) in vec2 a_uv;
uniform mat4 u_clip;
out vec3 v_pos;
out vec3 v_nrm;
out vec2 v_uv;
void main() {
  v_pos = a_pos;
  v_nrm = a_nrm;
  v_uv = a_uv;
  gl_Position = u_clip * vec4(a_pos, 1.0);
}`;
  const FS = `#version 300 es
precision highp float;
precision highp int;
precision highp sampler2D;
uniform sampler2D u_params;
uniform sampler2D u_extra;
uniform sampler2D u_shadow;
uniform sampler2D u_normals;
uniform bool u_normal_map;
uniform ivec2 u_size;
uniform vec3 u_eye;
uniform vec4 u_light;
uniform vec3 u_power;
uniform mat4 u_light_clip;
uniform bool u_shadows;
uniform float u_offset;
uniform float u_exposure;
uniform int u_mode;
uniform vec2 u_range;
uniform float u_ior;
uniform vec3 u_status[4];
in vec3 v_pos;
in vec3 v_nrm;
in vec2 v_uv;
out vec4 o_color;
const float PI = 3.14159265358979;
float srgb1(float c) {
  c = clamp(c, 0.0, 1.0);
  return c <= 0.0031308 ? 12.92 * c : 1.055 * pow(c, 1.0 / 2.4) - 0.055;
}
vec3 srgb(vec3 c) { return vec3(srgb1(c.r), srgb1(c.g), srgb1(c.b)); }
// viridis, as the figures' colour bars (polynomial fit by Mattias Jorgensen, CC0)
vec3 ramp(float t) {
  t = clamp(t, 0.0, 1.0);
  const vec3 c0 = vec3(0.2777, 0.0054, 0.3341), c1 = vec3(0.1051, 1.4046, 1.3846);
  const vec3 c2 = vec3(-0.3309, 0.2148, 0.0951), c3 = vec3(-4.6342, -5.7991, -19.3324);
  const vec3 c4 = vec3(6.2283, 14.1799, 56.6906), c5 = vec3(4.7764, -13.7451, -65.3530);
  const vec3 c6 = vec3(-5.4355, 4.6459, 26.3124);
  return c0 + t * (c1 + t * (c2 + t * (c3 + t * (c4 + t * (c5 + t * c6)))));
}
// The Ward BRDF (src/model/ward.rs): ρd/π + ρs·exp(−tan²θh/α²) / (4π α² √(cosθi cosθo)); with
// u_ior > 0 the coated lobe (src/model/ggx.rs): ρd/π T(θi) T(θo) + ρs F(ωi·h) D G1 G1 / (4 cosθi cosθo),
// T = (1 − ρs F) / (1 − ρs F0).
float fresnel(float c) {
  c = clamp(c, 0.0, 1.0);
  float ct = sqrt(max(0.0, 1.0 - (1.0 - c * c) / (u_ior * u_ior)));
  float rs = (c - u_ior * ct) / (c + u_ior * ct), rp = (u_ior * c - ct) / (u_ior * c + ct);
  return 0.5 * (rs * rs + rp * rp);
}
float tan2(float c) { return max(0.0, 1.0 - c * c) / (c * c); }
float g1(float t2, float a) { return 2.0 / (1.0 + sqrt(1.0 + a * a * t2)); }
vec3 brdf(vec3 rd, float rs, float a, vec3 n, vec3 wi, vec3 wo) {
  float ci = dot(n, wi), co = dot(n, wo);
  if (ci <= 0.0 || co <= 0.0) return vec3(0.0);
  vec3 h = normalize(wi + wo);
  float ch = dot(n, h);
  float lobe = 0.0;
  if (u_ior > 0.0) {
    if (ch > 0.0 && a > 0.0) {
      float t = tan2(ch), a2 = a * a, c2 = ch * ch, s = a2 + t;
      float d = a2 / (PI * c2 * c2 * s * s);
      lobe = fresnel(dot(wi, h)) * d * g1(tan2(ci), a) * g1(tan2(co), a) / (4.0 * ci * co);
    }
    float k = clamp(rs, 0.0, 1.0), t0 = 1.0 - k * fresnel(1.0);
    return rd / PI * ((1.0 - k * fresnel(ci)) * (1.0 - k * fresnel(co)) / (t0 * t0)) + vec3(rs * lobe);
  }
  if (ch > 0.0 && a > 0.0) {
    float c2 = ch * ch, ia2 = 1.0 / (a * a);
    lobe = exp(-(1.0 - c2) / c2 * ia2) * ia2 / (4.0 * PI * sqrt(ci * co));
  }
  return rd / PI + vec3(rs * lobe);
}
// The normal a pixel shades with where the maps hold normals and its nearest texel has one: the
// normal map bilinear between the centres of the four texels around it, of those within 25° of
// the nearest's (shade_direct.wgsl's shading_normal_at); else the mesh's n.
vec3 shading_normal(vec3 n, ivec2 near) {
  if (!u_normal_map) return n;
  vec3 c = texelFetch(u_normals, near, 0).xyz;
  if (dot(c, c) < 0.25) return n;
  c = normalize(c);
  vec2 f = vec2(v_uv.x * float(u_size.x), (1.0 - v_uv.y) * float(u_size.y)) - 0.5;
  vec2 i0 = floor(f), w = f - i0;
  vec3 sum = vec3(0.0);
  for (int k = 0; k < 4; k++) {
    ivec2 d = ivec2(k & 1, k >> 1);
    ivec2 q = ivec2(i0) + d;
    if (q.x < 0 || q.y < 0 || q.x >= u_size.x || q.y >= u_size.y) continue;
    vec3 m = texelFetch(u_normals, q, 0).xyz;
    if (dot(m, m) < 0.25) continue;
    m = normalize(m);
    if (dot(m, c) < 0.9) continue;
    sum += (d.x == 1 ? w.x : 1.0 - w.x) * (d.y == 1 ? w.y : 1.0 - w.y) * m;
  }
  return dot(sum, sum) > 0.0 ? normalize(sum) : c;
}
bool lit(vec3 p) {
  if (!u_shadows) return true;
  vec4 c = u_light_clip * vec4(p, 1.0);
  vec3 s = c.xyz / c.w * 0.5 + 0.5;
  if (any(lessThan(s, vec3(0.0))) || any(greaterThan(s, vec3(1.0)))) return true;
  // The nearest occluder over 3×3 shadow texels: an occluder seen edge-on from the light covers
  // less than a texel and would leave holes (light leaking through a wall) in a single sample.
  ivec2 size = textureSize(u_shadow, 0);
  ivec2 c0 = ivec2(s.xy * vec2(size));
  float nearest = 1.0;
  for (int dy = -1; dy <= 1; dy++)
    for (int dx = -1; dx <= 1; dx++)
      nearest = min(nearest, texelFetch(u_shadow, clamp(c0 + ivec2(dx, dy), ivec2(0), size - 1), 0).r);
  return s.z <= nearest;
}
void main() {
  // The back of a triangle reflects nothing (capture-format.md): shown dark red.
  if (!gl_FrontFacing) { o_color = u_mode == 5 ? vec4(1.0) : vec4(0.3, 0.06, 0.06, 1.0); return; }
  vec2 fs = vec2(u_size);
  ivec2 t = ivec2(clamp(floor(v_uv.x * fs.x), 0.0, fs.x - 1.0), clamp(floor((1.0 - v_uv.y) * fs.y), 0.0, fs.y - 1.0));
  if (u_mode == 5) {
    // The texel under a pixel, for the readout: 12 bits of column and of row.
    o_color = vec4(float(t.x & 255), float((t.x >> 8) | ((t.y >> 8) << 4)), float(t.y & 255), 255.0) / 255.0;
    return;
  }
  vec4 p = texelFetch(u_params, t, 0);
  vec2 q = texelFetch(u_extra, t, 0).xy;
  if (u_mode == 1) { o_color = vec4(srgb(p.rgb), 1.0); return; }
  // On the ρs and α maps, texels whose lobe was not measured there (status below 255: their
  // material's or interpolated) are crossed by pale stripes, fixed on the screen.
  bool guessed = q.y < 191.0 && mod(gl_FragCoord.x + gl_FragCoord.y, 6.0) < 2.0;
  if (u_mode == 2 || u_mode == 3) {
    vec3 c = ramp(u_mode == 2 ? p.a / u_range.x : q.x / u_range.y);
    o_color = vec4(guessed ? mix(c, vec3(1.0), 0.6) : c, 1.0);
    return;
  }
  if (u_mode == 4) {
    int k = q.y > 191.0 ? 0 : q.y > 95.0 ? 1 : q.y > 31.0 ? 2 : 3;
    o_color = vec4(u_status[k], 1.0);
    return;
  }
  vec3 n = shading_normal(normalize(v_nrm), t);
  vec3 gn = normalize(cross(dFdx(v_pos), dFdy(v_pos)));
  vec3 wo = normalize(u_eye - v_pos);
  if (dot(gn, wo) < 0.0) gn = -gn;
  vec3 wl, e;
  if (u_light.w == 0.0) {
    wl = normalize(u_light.xyz);
    e = u_power;
  } else {
    vec3 to = u_light.xyz - v_pos;
    float d2 = dot(to, to);
    wl = to * inversesqrt(d2);
    e = u_power / d2;
  }
  vec3 radiance = vec3(0.0);
  float nl = dot(n, wl);
  if (dot(gn, wl) > 0.0 && nl > 0.0 && lit(v_pos + gn * u_offset)) radiance = brdf(p.rgb, p.a, q.x, n, wl, wo) * e * nl;
  o_color = vec4(srgb(radiance * u_exposure), 1.0);
}`;
  const SHADOW_VS = `#version 300 es
layout(location = 0) in vec3 a_pos;
uniform mat4 u_clip;
void main() { gl_Position = u_clip * vec4(a_pos, 1.0); }`;
  const SHADOW_FS = `#version 300 es
precision highp float;
out vec4 o_color;
void main() { o_color = vec4(1.0); }`;

  const program = (vs, fs) => {
    const p = gl.createProgram();
    for (const [type, src] of [[gl.VERTEX_SHADER, vs], [gl.FRAGMENT_SHADER, fs]]) {
      const s = gl.createShader(type);
      gl.shaderSource(s, src);
      gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
      gl.attachShader(p, s);
    }
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(p));
    const u = {};
    const n = gl.getProgramParameter(p, gl.ACTIVE_UNIFORMS);
    for (let i = 0; i < n; i++) {
      const name = gl.getActiveUniform(p, i).name.replace('[0]', '');
      u[name] = gl.getUniformLocation(p, name);
    }
    return { p, u };
  };
  let shade, shadowProg;
  try {
    shade = program(VS, FS);
    shadowProg = program(SHADOW_VS, SHADOW_FS);
  } catch (err) {
    return say('The viewer\'s shaders did not compile here: ' + err.message);
  }

  const vao = gl.createVertexArray();
  gl.bindVertexArray(vao);
  [[mesh.position, 3], [mesh.normal, 3], [mesh.uv, 2]].forEach(([data, size], loc) => {
    const b = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, b);
    gl.bufferData(gl.ARRAY_BUFFER, data, gl.STATIC_DRAW);
    gl.enableVertexAttribArray(loc);
    gl.vertexAttribPointer(loc, size, gl.FLOAT, false, 0, 0);
  });
  const ibo = gl.createBuffer();
  gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, ibo);
  gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, mesh.index, gl.STATIC_DRAW);

  const texture = (internal, format, type, w, h, data) => {
    const t = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, t);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
    gl.texImage2D(gl.TEXTURE_2D, 0, internal, w, h, 0, format, type, data);
    for (const [k, v] of [
      [gl.TEXTURE_MIN_FILTER, gl.NEAREST], [gl.TEXTURE_MAG_FILTER, gl.NEAREST],
      [gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE], [gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE],
    ])
      gl.texParameteri(gl.TEXTURE_2D, k, v);
    return t;
  };
  // Row j of the maps is the image file's row j from the top; texelFetch(ivec2(i, j)) reads it.
  const paramsTex = texture(gl.RGBA16F, gl.RGBA, gl.HALF_FLOAT, maps.width, maps.height, maps.params);
  const extraTex = texture(gl.RG16F, gl.RG, gl.HALF_FLOAT, maps.width, maps.height, maps.extra);
  const normalsTex = maps.normals
    ? texture(gl.RGBA16F, gl.RGBA, gl.HALF_FLOAT, maps.width, maps.height, maps.normals)
    : texture(gl.RGBA16F, gl.RGBA, gl.HALF_FLOAT, 1, 1, new Uint16Array(4));
  const SHADOW_SIZE = Math.min(4096, gl.getParameter(gl.MAX_TEXTURE_SIZE));
  const shadowTex = texture(gl.DEPTH_COMPONENT24, gl.DEPTH_COMPONENT, gl.UNSIGNED_INT, SHADOW_SIZE, SHADOW_SIZE, null);
  const shadowFbo = gl.createFramebuffer();
  gl.bindFramebuffer(gl.FRAMEBUFFER, shadowFbo);
  gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.DEPTH_ATTACHMENT, gl.TEXTURE_2D, shadowTex, 0);
  gl.drawBuffers([gl.NONE]);
  gl.readBuffer(gl.NONE);
  // One pixel's texel id, read back for the readout.
  const pickTex = texture(gl.RGBA8, gl.RGBA, gl.UNSIGNED_BYTE, 1, 1, null);
  const pickDepth = gl.createRenderbuffer();
  gl.bindRenderbuffer(gl.RENDERBUFFER, pickDepth);
  gl.renderbufferStorage(gl.RENDERBUFFER, gl.DEPTH_COMPONENT24, 1, 1);
  const pickFbo = gl.createFramebuffer();
  gl.bindFramebuffer(gl.FRAMEBUFFER, pickFbo);
  gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, pickTex, 0);
  gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.DEPTH_ATTACHMENT, gl.RENDERBUFFER, pickDepth);
  gl.bindFramebuffer(gl.FRAMEBUFFER, null);

  // ---------------------------------------------------------------- state
  const MODES = ['shaded', 'diffuse', 'specular', 'roughness', 'status'];
  const shots = D.shots;
  // `moved`: the view or the light has left the chosen shot's (the photograph no longer shows
  // what the canvas does).
  const state = { view: null, light: null, power: null, exposure: 1, stops: 0, mode: 0, shot: -1, drag: 'view', moved: false };

  const setLight = (k) => {
    const l = D.lights[k];
    state.light = l.vec.slice();
    state.power = l.power.slice();
  };
  const setShot = (k) => {
    const s = shots[k];
    state.shot = k;
    state.view = copyView(D.cameras[s.camera]);
    setLight(s.light);
    state.exposure = s.exposure;
    state.moved = false;
  };
  if (shots.length) setShot(Math.min(Math.max(0, parseInt(hash.get('shot') || '0', 10) || 0), shots.length - 1));
  else {
    state.view = copyView(D.cameras[0]);
    setLight(0);
    state.exposure = D.exposure;
  }
  if (hash.has('camera')) {
    const c = D.cameras.find((c) => c.name === hash.get('camera'));
    if (c) state.view = copyView(c);
  }
  if (hash.has('light') && D.lights[+hash.get('light')]) setLight(+hash.get('light'));
  if (hash.has('exposure') && +hash.get('exposure') > 0) state.exposure = +hash.get('exposure');
  if (hash.has('mode') && MODES.includes(hash.get('mode'))) state.mode = MODES.indexOf(hash.get('mode'));
  // The texel under each pixel as colour (red: column's low byte, blue: row's, green: their
  // high bits; white where no surface): for checking the texel rule against the CPU renderer's.
  if (hash.get('mode') === 'texel') state.mode = 5;

  // The shadow map's view: from a point light toward the object's bounding sphere, or along a
  // directional light over it. A point light inside the sphere casts no shadows here.
  const shadowSetup = () => {
    const l = state.light;
    if (l[3] === 0) {
      const d = norm(l.slice(0, 3));
      const v = lookAt(add(center, scale(d, 2 * radius)), center, SHADOW_SIZE, 1);
      return { clip: orthographic(v, radius * 1.02, radius * 0.98, radius * 3.02), texel: (2.04 * radius) / SHADOW_SIZE };
    }
    const to = sub(center, l);
    const d = Math.hypot(to[0], to[1], to[2]);
    if (d <= radius * 1.02) return null;
    const fov = 2 * Math.asin((radius * 1.02) / d);
    const v = lookAt(l.slice(0, 3), center, SHADOW_SIZE, fov);
    const near = Math.max(d - radius * 1.02, d * 1e-4);
    return { clip: perspective(v, near, d + radius * 1.02), texel: (2 * Math.tan(fov / 2) * d) / SHADOW_SIZE };
  };

  const viewClip = (v) => {
    const d = Math.hypot(...sub(v.origin, center));
    const near = Math.max(d - radius * 1.5, radius * 1e-3);
    return perspective(v, near, d + radius * 1.5);
  };

  const draw = (target) => {
    const v = state.view;
    const shadow = state.mode === 0 && !target ? shadowSetup() : null;
    gl.bindVertexArray(vao);
    gl.disable(gl.CULL_FACE);
    gl.enable(gl.DEPTH_TEST);
    if (shadow) {
      gl.bindFramebuffer(gl.FRAMEBUFFER, shadowFbo);
      gl.viewport(0, 0, SHADOW_SIZE, SHADOW_SIZE);
      gl.clear(gl.DEPTH_BUFFER_BIT);
      gl.useProgram(shadowProg.p);
      gl.uniformMatrix4fv(shadowProg.u.u_clip, false, shadow.clip);
      gl.enable(gl.POLYGON_OFFSET_FILL);
      gl.polygonOffset(1.5, 2.0);
      gl.drawElements(gl.TRIANGLES, mesh.index.length, gl.UNSIGNED_INT, 0);
      gl.disable(gl.POLYGON_OFFSET_FILL);
    }
    const u = shade.u;
    gl.useProgram(shade.p);
    gl.uniformMatrix4fv(u.u_clip, false, viewClip(v));
    gl.uniform3fv(u.u_eye, v.origin);
    gl.uniform4fv(u.u_light, state.light);
    gl.uniform3fv(u.u_power, state.power);
    gl.uniform1i(u.u_shadows, shadow ? 1 : 0);
    if (shadow) gl.uniformMatrix4fv(u.u_light_clip, false, shadow.clip);
    gl.uniform1f(u.u_offset, shadow ? shadow.texel * 3 : 0);
    gl.uniform1f(u.u_exposure, state.exposure * Math.pow(2, state.stops));
    gl.uniform2i(u.u_size, maps.width, maps.height);
    gl.uniform2f(u.u_range, D.maps.rho_s_max || 1, D.maps.alpha_max || 1);
    gl.uniform1f(u.u_ior, D.maps.ior || 0);
    gl.uniform3fv(u.u_status, D.status.flatMap((c) => c.color.map((x) => x / 255)));
    gl.uniform1i(u.u_normal_map, maps.normals ? 1 : 0);
    [[paramsTex, 'u_params'], [extraTex, 'u_extra'], [shadowTex, 'u_shadow'], [normalsTex, 'u_normals']].forEach(([t, name], unit) => {
      gl.activeTexture(gl.TEXTURE0 + unit);
      gl.bindTexture(gl.TEXTURE_2D, t);
      gl.uniform1i(u[name], unit);
    });
    if (target) {
      // The pick: only the pixel (x, y) of the view, in the 1×1 framebuffer.
      gl.bindFramebuffer(gl.FRAMEBUFFER, pickFbo);
      gl.viewport(-target.x, -(v.height - 1 - target.y), v.width, v.height);
      gl.uniform1i(u.u_mode, 5);
      gl.clearColor(1, 1, 1, 1);
    } else {
      // A shot of another camera may have another image size.
      if (canvas.width !== v.width || canvas.height !== v.height) {
        canvas.width = v.width;
        canvas.height = v.height;
      }
      gl.bindFramebuffer(gl.FRAMEBUFFER, null);
      gl.viewport(0, 0, v.width, v.height);
      gl.uniform1i(u.u_mode, state.mode);
      if (state.mode === 5) gl.clearColor(1, 1, 1, 1);
      else gl.clearColor(0.08, 0.08, 0.09, 1);
    }
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.drawElements(gl.TRIANGLES, mesh.index.length, gl.UNSIGNED_INT, 0);
    gl.activeTexture(gl.TEXTURE2);
    gl.bindTexture(gl.TEXTURE_2D, null);
    if (target) {
      const px = new Uint8Array(4);
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
      gl.bindFramebuffer(gl.FRAMEBUFFER, null);
      if (px[0] === 255 && px[1] === 255 && px[2] === 255) return null;
      return { i: px[0] + 256 * (px[1] & 15), j: px[2] + 256 * (px[1] >> 4) };
    }
    return null;
  };

  canvas.width = state.view.width;
  canvas.height = state.view.height;
  if (solo) {
    document.body.replaceChildren(canvas);
    document.body.style.margin = '0';
    document.body.style.background = '#000';
    canvas.style.cssText = 'position:absolute;left:0;top:0;width:' + canvas.width + 'px;height:' + canvas.height + 'px';
    draw();
    document.title = 'gpu-reflect viewer: drawn';
    return;
  }

  // ---------------------------------------------------------------- page
  const style = document.createElement('style');
  style.textContent =
    '.gr-row{display:flex;flex-wrap:wrap;gap:12px;align-items:flex-start}' +
    '.gr-pane{text-align:center;font-size:.9em;color:#555;width:min(512px,90vw)}' +
    '.gr-pane canvas,.gr-pane img{display:block;width:100%;height:auto;image-rendering:pixelated;background:#141417;touch-action:none;border-radius:2px}' +
    '.gr-pane canvas{cursor:grab}' +
    '.gr-controls{margin:.6em 0;display:flex;flex-wrap:wrap;gap:.4em 1.2em;align-items:center}' +
    '.gr-controls label{white-space:nowrap}.gr-readout{font:13px/1.4 ui-monospace,monospace;color:#333;min-height:1.4em}' +
    '.gr-legend span{display:inline-block;width:.9em;height:.9em;margin:0 .3em 0 .8em;vertical-align:-.1em;border:1px solid #999}' +
    '.gr-bar{display:inline-block;width:160px;height:.8em;vertical-align:middle;margin:0 .4em;border:1px solid #999;' +
    'background:linear-gradient(90deg,#440154,#3b528b,#21918c,#5ec962,#fde725)}';
  document.head.appendChild(style);

  const el = (tag, props, ...children) => {
    const e = Object.assign(document.createElement(tag), props || {});
    e.append(...children);
    return e;
  };
  const controls = el('div', { className: 'gr-controls' });
  const modeNames = ['shaded (relit)', 'ρd', 'ρs', 'α', 'status'];
  const modeInputs = modeNames.map((name, k) => {
    const input = el('input', { type: 'radio', name: 'gr-mode', checked: k === state.mode });
    input.addEventListener('change', () => { state.mode = k; update(); });
    controls.append(el('label', {}, input, ' ' + name));
    return input;
  });
  const shotSelect = el('select', { title: 'a photographed shot: its camera, its light and its photograph' });
  shots.forEach((s, k) =>
    shotSelect.append(el('option', { value: k, textContent: s.image + ' (' + D.cameras[s.camera].name + ', light ' + s.light + (s.holdout ? ', held out' : '') + ')' })));
  shotSelect.value = String(Math.max(0, state.shot));
  shotSelect.addEventListener('change', () => { setShot(+shotSelect.value); showShot(); update(); });
  if (shots.length) controls.append(el('label', {}, 'shot ', shotSelect));
  const stops = el('input', { type: 'range', min: -6, max: 6, step: 0.25, value: 0 });
  const stopsText = el('span', {});
  stops.addEventListener('input', () => { state.stops = +stops.value; update(); });
  controls.append(el('label', {}, 'exposure ', stops, ' ', stopsText));
  const dragInputs = ['view', 'light'].map((what) => {
    const input = el('input', { type: 'radio', name: 'gr-drag', checked: what === 'view' });
    input.addEventListener('change', () => { state.drag = what; });
    controls.append(el('label', {}, input, ' drag turns the ' + what));
    return input;
  });
  const reset = el('button', { type: 'button', textContent: 'back to the shot' });
  reset.addEventListener('click', () => { if (shots.length) setShot(state.shot); state.stops = 0; stops.value = 0; showShot(); update(); });
  controls.append(reset);

  const photo = el('img', { alt: 'photograph of the chosen shot' });
  const photoCaption = el('div', {});
  const legend = el('div', { className: 'gr-legend' });
  const readout = el('div', { className: 'gr-readout', textContent: 'point at the object to read its texel' });
  root.append(
    el('div', { className: 'gr-row' },
      el('div', { className: 'gr-pane' }, canvas, el('div', { textContent: 'relit here: direct light under the estimated maps' })),
      el('div', { className: 'gr-pane' }, photo, photoCaption)),
    controls, legend, readout);

  const showShot = () => {
    const s = shots[state.shot];
    if (!s) { photo.hidden = true; return; }
    photo.hidden = !s.photo;
    if (s.photo && photo.getAttribute('src') !== prefix + s.photo) photo.src = prefix + s.photo;
    photoCaption.replaceChildren(state.moved
      ? 'photograph ' + s.image + ' from its own camera and light: the view or the light has moved since (“back to the shot” returns)'
      : 'photograph ' + s.image + ': the same camera, light and exposure');
    if (s.holdout) {
      photoCaption.append(' · this light was held out of the fit: ',
        el('a', { href: prefix + s.holdout, textContent: 'photo, relit with interreflections, difference' }));
    }
  };
  const showLegend = () => {
    const m = state.mode;
    stopsText.textContent = '×' + (state.exposure * Math.pow(2, state.stops)).toPrecision(3);
    if (m === 4) {
      legend.replaceChildren(...D.status.flatMap((c) => [
        el('span', { style: 'background:rgb(' + c.color.join(',') + ')' }), c.label]));
    } else if (m === 2 || m === 3) {
      const max = m === 2 ? D.maps.rho_s_max : D.maps.alpha_max;
      legend.replaceChildren((m === 2 ? 'ρs' : 'α') + ': 0', el('i', { className: 'gr-bar' }), max.toPrecision(3),
        '; striped: not measured at the texel (its material\'s lobe, or interpolated)');
    } else if (m === 1) {
      legend.replaceChildren('ρd as an sRGB colour (1 = white)');
    } else {
      legend.replaceChildren('radiance × exposure, sRGB; ' + (state.light[3] === 0 ? 'directional light' : 'point light') +
        (shadowSetup() ? ', with cast shadows' : ' inside the object\'s bounds: no cast shadows') +
        (maps.normals ? ', shaded with the normal map (normal.exr)' : '') +
        '; direct light only; dark red: the back of a surface; ' + lightText());
    }
  };

  // Where the light is: the unit direction from the object's centre toward it (world frame),
  // and a point light's distance, in metres as the capture gives them.
  const lightText = () => {
    const l = state.light;
    const to = l[3] === 0 ? norm(l.slice(0, 3)) : norm(sub(l.slice(0, 3), center));
    const d = l[3] === 0 ? '' : ', ' + Math.hypot(...sub(l.slice(0, 3), center)).toPrecision(3) + ' m away';
    return 'light toward (' + to.map((x) => x.toFixed(2)).join(', ') + ')' + d + (state.moved ? ', moved' : ', the shot\'s');
  };

  // Drawn at once: browsers already deliver pointer moves and wheel turns once per frame.
  const update = () => {
    showLegend();
    if (state.shot >= 0) showShot();
    draw();
  };

  // Drags: orbit the view about the object's centre, or turn the light about it.
  let last = null;
  canvas.addEventListener('contextmenu', (e) => e.preventDefault());
  canvas.addEventListener('pointerdown', (e) => {
    last = { x: e.clientX, y: e.clientY, light: e.button === 2 || e.shiftKey || state.drag === 'light' };
    try {
      canvas.setPointerCapture(e.pointerId);
    } catch (_) {
      // A pointer the browser does not track (a synthetic event) is followed without capture.
    }
  });
  canvas.addEventListener('pointerup', () => { last = null; });
  canvas.addEventListener('pointermove', (e) => {
    if (!last) return pick(e);
    const dx = e.clientX - last.x, dy = e.clientY - last.y;
    const k = (Math.PI / canvas.getBoundingClientRect().width) * 1.2;
    last.x = e.clientX;
    last.y = e.clientY;
    const v = state.view;
    const up = scale(v.y, -1), right = v.x;
    const turn = (p, sign) => rotate(rotate(p, up, sign * dx * k), right, sign * dy * k);
    state.moved = true;
    if (last.light) {
      if (state.light[3] === 0) state.light = [...norm(turn(state.light.slice(0, 3), 1)), 0];
      else state.light = [...add(center, turn(sub(state.light, center), 1)), 1];
    } else {
      v.origin = add(center, turn(sub(v.origin, center), -1));
      v.x = norm(turn(v.x, -1));
      v.y = norm(turn(v.y, -1));
      v.z = norm(turn(v.z, -1));
    }
    update();
  });
  canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    const v = state.view;
    v.origin = add(center, scale(sub(v.origin, center), Math.exp(e.deltaY * 0.001)));
    state.moved = true;
    update();
  }, { passive: false });

  const fmt = (x) => (Math.abs(x) >= 0.01 || x === 0 ? x.toFixed(3) : x.toExponential(2));
  const pick = (e) => {
    const r = canvas.getBoundingClientRect();
    const x = Math.floor(((e.clientX - r.left) / r.width) * canvas.width);
    const y = Math.floor(((e.clientY - r.top) / r.height) * canvas.height);
    if (x < 0 || y < 0 || x >= canvas.width || y >= canvas.height) return;
    const t = draw({ x, y });
    if (!t) { readout.textContent = 'no surface under the pointer'; return; }
    const k = t.j * maps.width + t.i;
    const c = (a, i) => half(a[i]);
    const status = c(maps.extra, 2 * k + 1);
    const label = (D.status.find((s) => s.value === Math.round(status)) || { label: String(status) }).label;
    readout.textContent = 'texel (' + t.i + ', ' + t.j + '): ρd ' + [0, 1, 2].map((i) => fmt(c(maps.params, 4 * k + i))).join(' ') +
      ' · ρs ' + fmt(c(maps.params, 4 * k + 3)) + ' · α ' + fmt(c(maps.extra, 2 * k)) + ' · ' + label;
  };

  modeInputs[state.mode].checked = true;
  dragInputs[0].checked = true;
  showShot();
  update();
})();
