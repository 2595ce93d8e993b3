// Drawing a crowd (src/render/mod.rs): each agent an arrowhead pointing
// along its heading, instanced straight from the crowd's instance buffer
// (src/packed/layout.rs CrowdInstance: position, heading), and the paths
// as faint lines, through an orthographic camera.

// The camera: a point p of path space lands at pixel-space
// ((p - origin) . u, (p - origin) . v) * pixels_per_unit from the centre of
// the image, x right and y up; glyph: the arrowhead's tip distance from the
// agent, in pixels; ndc_per_pixel: 2 / (width, height).
// toward: the unit direction towards the viewer; light: the characters'
// light (unit, towards it); depth.x: NDC depth per unit towards the viewer.
struct View {
    origin: vec4<f32>,
    u: vec4<f32>,
    v: vec4<f32>,
    ndc_per_pixel: vec2<f32>,
    pixels_per_unit: f32,
    glyph: f32,
    line_color: vec4<f32>,
    toward: vec4<f32>,
    light: vec4<f32>,
    depth: vec4<f32>,
}

@group(0) @binding(0) var<uniform> view: View;

// Pixels from the image's centre (x right, y up) of a point of path space.
fn to_pixels(p: vec4<f32>) -> vec2<f32> {
    let d = p - view.origin;
    return vec2<f32>(dot(d, view.u), dot(d, view.v)) * view.pixels_per_unit;
}

struct Out {
    @builtin(position) position: vec4<f32>,
    @location(0) color: vec4<f32>,
}

// Eight colours an agent picks from by its index.
fn agent_color(i: u32) -> vec4<f32> {
    let k = ((i * 2654435761u) >> 29u) & 7u;
    var c = array<vec3<f32>, 8>(
        vec3<f32>(0.98, 0.36, 0.33),
        vec3<f32>(0.99, 0.71, 0.25),
        vec3<f32>(0.55, 0.85, 0.35),
        vec3<f32>(0.27, 0.78, 0.86),
        vec3<f32>(0.45, 0.55, 0.99),
        vec3<f32>(0.82, 0.47, 0.95),
        vec3<f32>(0.99, 0.56, 0.75),
        vec3<f32>(0.95, 0.95, 0.90),
    );
    return vec4<f32>(c[k], 1.0);
}

// Corner `k` of agent `ii`'s arrowhead (a crowd without particles: its
// instances are position, heading): the tip `glyph` pixels ahead along
// the heading (as seen by the camera; +x where it is zero), the two back
// corners 0.6 glyph behind and 0.55 glyph to either side. An agent whose
// `visible` is 0 collapses to a point off screen.
@vertex
fn agent_vs(
    @builtin(vertex_index) k: u32,
    @builtin(instance_index) ii: u32,
    @location(0) position: vec4<f32>,
    @location(1) heading: vec4<f32>,
    @location(2) visible: f32,
) -> Out {
    return arrowhead(k, ii, position, heading, visible);
}

// The same for a crowd with particles: `alive` is the instance's life.y,
// written by the frame's dispatch.
@vertex
fn particle_vs(
    @builtin(vertex_index) k: u32,
    @builtin(instance_index) ii: u32,
    @location(0) position: vec4<f32>,
    @location(1) heading: vec4<f32>,
    @location(2) visible: f32,
    @location(3) alive: f32,
) -> Out {
    return arrowhead(k, ii, position, heading, visible * alive);
}

fn arrowhead(k: u32, ii: u32, position: vec4<f32>, heading: vec4<f32>, visible: f32) -> Out {
    var out: Out;
    out.color = agent_color(ii);
    if visible == 0.0 {
        out.position = vec4<f32>(-4.0, -4.0, 0.0, 1.0);
        return out;
    }
    let c = to_pixels(position);
    var d = vec2<f32>(dot(heading, view.u), dot(heading, view.v));
    let l = length(d);
    if l > 1e-12 {
        d = d / l;
    } else {
        d = vec2<f32>(1.0, 0.0);
    }
    let side = vec2<f32>(-d.y, d.x);
    var corner = array<vec2<f32>, 3>(
        vec2<f32>(1.0, 0.0),
        vec2<f32>(-0.6, 0.55),
        vec2<f32>(-0.6, -0.55),
    );
    let q = corner[k] * view.glyph;
    let px = c + d * q.x + side * q.y;
    out.position = vec4<f32>(px * view.ndc_per_pixel, 0.0, 1.0);
    return out;
}

// A vertex of the paths' line list.
@vertex
fn line_vs(@location(0) p: vec4<f32>) -> Out {
    var out: Out;
    out.position = vec4<f32>(to_pixels(p) * view.ndc_per_pixel, 0.0, 1.0);
    out.color = view.line_color;
    return out;
}

@fragment
fn fs(in: Out) -> @location(0) vec4<f32> {
    return in.color;
}

// Characters (src/render/mod.rs Renderer::set_characters): each vertex of
// a character's mesh skinned by its four joints' matrices from the
// palette (src/gpu/characters.rs GpuCharacters: three vec4 rows a joint,
// agent after agent from the character's base), instance ii being the
// character's ii-th agent; flat shaded by the light in the material's
// colour.
struct Mesh {
    base: u32,
    joints: u32,
    color: vec4<f32>,
}

@group(1) @binding(0) var<storage, read> palette: array<vec4<f32>>;
@group(1) @binding(1) var<uniform> mesh: Mesh;

struct MeshOut {
    @builtin(position) position: vec4<f32>,
    @location(0) world: vec3<f32>,
}

@vertex
fn character_vs(
    @builtin(instance_index) ii: u32,
    @location(0) p: vec3<f32>,
    @location(1) joints: vec4<u32>,
    @location(2) weights: vec4<f32>,
) -> MeshOut {
    let v = vec4<f32>(p, 1.0);
    var x = vec3<f32>(0.0);
    for (var k = 0u; k < 4u; k++) {
        let o = 3u * (mesh.base + mesh.joints * ii + joints[k]);
        x += weights[k] * vec3<f32>(dot(palette[o], v), dot(palette[o + 1u], v), dot(palette[o + 2u], v));
    }
    let w = vec4<f32>(x, 0.0);
    var out: MeshOut;
    let depth = dot(w - view.origin, view.toward) * view.depth.x;
    out.position = vec4<f32>(to_pixels(w) * view.ndc_per_pixel, clamp(0.5 - depth, 0.0, 1.0), 1.0);
    out.world = x;
    return out;
}

@fragment
fn character_fs(in: MeshOut) -> @location(0) vec4<f32> {
    let n = cross(dpdx(in.world), dpdy(in.world));
    let l = length(n);
    var shade = 1.0;
    if l > 0.0 {
        shade = 0.35 + 0.65 * abs(dot(n / l, view.light.xyz));
    }
    return vec4<f32>(mesh.color.rgb * shade, 1.0);
}
