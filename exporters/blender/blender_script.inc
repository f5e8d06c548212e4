R"PYTHON(
# ---- Fixed part: builds SCENE (above) in an empty file and renders it with Cycles ---------------
# Every mapping is derived in docs/blender.md.
import math
import sys
import time

import bpy
from mathutils import Matrix

PI = math.pi
# Point and spot light (docs/blender.md, "Point light power"): a white Lambert surface returns
# albedo * P * cos / (4 pi^2 d^2) for power P (P / (4 pi) W/sr radiant intensity, the BSDF
# albedo / pi). The Light Falloff node's Constant output (strength * d^2) cancels the d^2, so
# P = 4 pi^2 Ld gives kd * Ld * cos exactly.
POINT_POWER = 4.0 * PI * PI
# Sun (docs/blender.md, "Directional light"): irradiance S (W/m^2) on a Lambert surface gives
# albedo * S * cos / pi, so S = pi * Ld.
SUN_STRENGTH = PI
# coverage: red 1 on every object, green its index (the comparison's mask), whatever the mode.
# geometric_normal: (Ng + 1) / 2 with Ng the face normal turned towards the viewer, as Cycles' BSDFs use it.
PASSES = ('all', 'ambient', 'diffuse', 'specular', 'coverage', 'geometric_normal')


def clear_data(keep=()):
    for collection in (bpy.data.objects, bpy.data.meshes, bpy.data.materials, bpy.data.lights,
                       bpy.data.cameras, bpy.data.worlds, bpy.data.node_groups, bpy.data.images):
        for item in list(collection):
            if collection is bpy.data.images and item.name == 'Render Result':
                continue
            if item in keep:
                continue
            collection.remove(item)


# This script's mesh objects, while Blender still holds them: a batch renders several passes of
# one scene in one process, and only materials and lights differ between passes. The token
# tells them from another script's objects of the same names.
TOKEN = '%x' % id(SCENE)
_meshes = []


def cached_meshes():
    for ob in _meshes:
        try:
            if ob.get('phongref_token') != TOKEN:
                return None
        except ReferenceError:  # removed by another script's build
            return None
    return _meshes if _meshes else None


def setup_render(scene, samples):
    scene.render.engine = 'CYCLES'
    c = scene.cycles
    c.device = 'CPU'
    c.samples = samples
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.seed = 0
    c.use_animated_seed = False
    # Direct light only: no indirect bounces of any kind. Transparent bounces stay available for
    # one-sided scenes (a culled back face is a Transparent BSDF the ray passes through).
    c.max_bounces = 0
    c.diffuse_bounces = 0
    c.glossy_bounces = 0
    c.transmission_bounces = 0
    c.volume_bounces = 0
    c.transparent_max_bounces = 0 if SCENE['two_sided'] else 64
    c.caustics_reflective = False
    c.caustics_refractive = False
    c.sample_clamp_direct = 0.0
    # Cycles drops light samples whose contribution is below this threshold (default 0.01) at
    # random and boosts the rest: dim light came out as 0 or 1.3x at one sample. Zero keeps every one.
    c.light_sampling_threshold = 0.0
    c.sample_clamp_indirect = 0.0
    # A Gaussian of width 0.01 px puts every sample at the pixel centre (the rasteriser's sample
    # position); the box filter would integrate the whole pixel.
    c.pixel_filter_type = 'GAUSSIAN'
    c.filter_width = 0.01
    r = scene.render
    r.resolution_x = SCENE['width']
    r.resolution_y = SCENE['height']
    r.resolution_percentage = 100
    r.pixel_aspect_x = 1.0
    r.pixel_aspect_y = 1.0
    r.film_transparent = False
    r.use_border = False
    r.use_persistent_data = False
    r.threads_mode = 'AUTO'
    scene.view_settings.view_transform = 'Standard'
    scene.view_settings.look = 'None'
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    s = r.image_settings
    s.file_format = 'OPEN_EXR'
    s.color_depth = '32'
    s.color_mode = 'RGB'
    s.exr_codec = 'ZIP'
    world = bpy.data.worlds.new('phongref_world')
    world.use_nodes = True
    bg = world.node_tree.nodes.get('Background')
    bg.inputs['Color'].default_value = (0.0, 0.0, 0.0, 1.0)
    bg.inputs['Strength'].default_value = 0.0
    scene.world = world


def build_camera(scene):
    cam = SCENE['camera']
    data = bpy.data.cameras.new('phongref_camera')
    data.sensor_fit = 'HORIZONTAL'
    if cam['type'] == 'perspective':
        data.type = 'PERSP'
        data.angle = cam['angle']  # horizontal field of view with sensor_fit HORIZONTAL
    else:
        data.type = 'ORTHO'
        data.ortho_scale = cam['ortho_scale']  # view-volume width with sensor_fit HORIZONTAL
    data.clip_start = cam['near']
    data.clip_end = cam['far']
    data.shift_x = 0.0
    data.shift_y = 0.0
    ob = bpy.data.objects.new('phongref_camera', data)
    # Blender keeps matrix_world as location, rotation and scale: in its default XYZ Euler mode a
    # camera whose right vector is near +-Z decomposes at gimbal lock, where float asin loses
    # ~1e-4 rad (measured: the image 0.06 px off). A quaternion decomposes stably everywhere.
    ob.rotation_mode = 'QUATERNION'
    ob.matrix_world = Matrix(cam['matrix'])  # rows; a bare tuple would be read column-major
    scene.collection.objects.link(ob)
    scene.camera = ob


class Nodes:
    """Small helpers over a shader node tree; inputs are sockets or constants."""

    def __init__(self, tree):
        self.tree = tree
        self.nodes = tree.nodes
        self.links = tree.links

    def feed(self, socket, value):
        if isinstance(value, bpy.types.NodeSocket):
            self.links.new(value, socket)
        elif value is not None:
            socket.default_value = value

    def vmath(self, op, a, b=None, scale=None, c=None):
        n = self.nodes.new('ShaderNodeVectorMath')
        n.operation = op
        self.feed(n.inputs[0], a)
        self.feed(n.inputs[1], b)
        if scale is not None:
            self.feed(n.inputs[3], scale)
        self.feed(n.inputs[2], c)  # MULTIPLY_ADD: a * b + c
        return n.outputs['Value'] if op in ('DOT_PRODUCT', 'LENGTH', 'DISTANCE') else n.outputs['Vector']

    def math(self, op, a, b=None, c=None, clamp=False):
        n = self.nodes.new('ShaderNodeMath')
        n.operation = op
        n.use_clamp = clamp
        self.feed(n.inputs[0], a)
        self.feed(n.inputs[1], b)
        self.feed(n.inputs[2], c)
        return n.outputs[0]

    def const(self, xyz):
        n = self.nodes.new('ShaderNodeCombineXYZ')
        for i in range(3):
            n.inputs[i].default_value = xyz[i]
        return n.outputs[0]


def shading_normal(g):
    """Unit normal: the exported per-vertex normal, interpolated and renormalised (a zero
    interpolated normal stays zero), flipped towards the viewer on two-sided scenes."""
    geo = g.nodes.new('ShaderNodeNewGeometry')
    attr = g.nodes.new('ShaderNodeAttribute')
    attr.attribute_type = 'GEOMETRY'
    attr.attribute_name = 'phongref_normal'
    v = g.vmath('NORMALIZE', geo.outputs['Incoming'])
    n = g.vmath('NORMALIZE', attr.outputs['Vector'])
    if SCENE['two_sided']:
        n_dot_v = g.vmath('DOT_PRODUCT', n, v)
        flip = g.math('MULTIPLY_ADD', g.math('LESS_THAN', n_dot_v, 0.0), -2.0, 1.0)  # -1 where n.v < 0
        n = g.vmath('SCALE', n, scale=flip)
    return geo, n, v


def finish(g, mat, shader):
    out = g.nodes.new('ShaderNodeOutputMaterial')
    out.target = 'CYCLES'
    if shader is None:  # nothing in this pass: black, but still opaque from the front
        black = g.nodes.new('ShaderNodeEmission')
        black.inputs['Strength'].default_value = 0.0
        shader = black.outputs[0]
    if not SCENE['two_sided']:  # culled back faces let what is behind show, in every pass
        geo = g.nodes.new('ShaderNodeNewGeometry')
        mix = g.nodes.new('ShaderNodeMixShader')
        g.links.new(geo.outputs['Backfacing'], mix.inputs[0])
        g.links.new(shader, mix.inputs[1])
        g.links.new(g.nodes.new('ShaderNodeBsdfTransparent').outputs[0], mix.inputs[2])
        shader = mix.outputs[0]
    g.links.new(shader, out.inputs['Surface'])


def add_shader(g, a, b):
    if a is None:
        return b
    if b is None:
        return a
    n = g.nodes.new('ShaderNodeAddShader')
    g.links.new(a, n.inputs[0])
    g.links.new(b, n.inputs[1])
    return n.outputs[0]


def new_material(name):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    mat.node_tree.nodes.clear()
    # An Emission term is exact only when it is not also sampled as a light (Blender 3.4 name).
    mat.cycles.sample_as_light = False
    return mat


def exact_material(m, pass_name, lights):
    """phongref's model (docs/shading.md) as nodes: ke + ka La + sum_i att_i spot_i
    (kd Ld_i max(n.l, 0) + ks Ls_i S_i), S_i = 0 where n.l <= 0; emitted with strength 1.
    The constants (ambient, kd_Ld, ks_Ls, spot_chord2_max) come from phongref's src/shading/phong.h;
    each node group below names the phong.h formula it spells out per pixel."""
    mat = new_material(m['name'])
    g = Nodes(mat.node_tree)
    geo, n, v = shading_normal(g)
    p = geo.outputs['Position']
    acc = None

    def add(term):
        nonlocal acc
        acc = term if acc is None else g.vmath('ADD', acc, term)

    if pass_name in ('all', 'ambient') and any(m['ambient']):
        add(g.const(m['ambient']))
    for light in lights:
        kd_ld = m['kd_Ld'][light['index']]
        ks_ls = m['ks_Ls'][light['index']]
        want_d = pass_name in ('all', 'diffuse') and any(kd_ld)
        want_s = pass_name in ('all', 'specular') and any(ks_ls)
        if not (want_d or want_s):
            continue
        if light['type'] == 'directional':
            l = g.const(light['l'])
            factor = None
        else:
            to_light = g.vmath('SUBTRACT', tuple(light['position']), p)
            d = g.vmath('LENGTH', to_light)
            l = g.vmath('NORMALIZE', to_light)
            a, b, c = light['attenuation']
            if (a, b, c) == (1.0, 0.0, 0.0):
                factor = None
            else:  # light_attenuation: 1 / (a + d (b + c d))
                factor = g.math('DIVIDE', 1.0, g.math('MULTIPLY_ADD', d, g.math('MULTIPLY_ADD', d, c, b), a))
            if light['type'] == 'spot':
                cos_angle = g.vmath('DOT_PRODUCT', l, tuple(-x for x in light['direction']))
                # inside_spot_chord: |l + s|^2 <= 4 sin^2(cutoff / 2), boundary included, as the
                # kernels test it: in float, -l.s >= cos(cutoff) lights every point within ~3e-4 rad
                # of the axis, the whole view at cutoff 1e-3 degrees (phong.h spot_chord2_max)
                chord = g.vmath('ADD', l, tuple(light['direction']))
                outside = g.math('GREATER_THAN', g.vmath('DOT_PRODUCT', chord, chord), light['spot_chord2_max'])
                inside = g.math('SUBTRACT', 1.0, outside)
                spot = inside
                if light['exponent'] != 0:
                    spot = g.math('MULTIPLY', inside,
                                  g.math('POWER', g.math('MAXIMUM', cos_angle, 0.0), light['exponent']))
                factor = spot if factor is None else g.math('MULTIPLY', factor, spot)
        n_dot_l = g.vmath('DOT_PRODUCT', n, l)
        lit = g.math('GREATER_THAN', n_dot_l, 0.0)  # is_lit: n.l > 0
        gate = lit if factor is None else g.math('MULTIPLY', lit, factor)
        if want_d:
            add(g.vmath('SCALE', tuple(kd_ld), scale=g.math('MULTIPLY', gate, n_dot_l)))
        if want_s:
            if m['model'] == 'phong':  # phong_cosine: r = 2 (n.l) n - l, S = max(r.v, 0)^alpha
                r = g.vmath('SUBTRACT', g.vmath('SCALE', n, scale=g.math('MULTIPLY', n_dot_l, 2.0)), l)
                cosine = g.vmath('DOT_PRODUCT', r, v)
            else:  # blinn_phong_cosine: h = normalize(l + v), S = max(n.h, 0)^alpha
                cosine = g.vmath('DOT_PRODUCT', n, g.vmath('NORMALIZE', g.vmath('ADD', l, v)))
            clamped = g.math('MAXIMUM', cosine, 0.0, clamp=True)  # clamp_cosine: to [0, 1]
            S = g.math('POWER', clamped, m['shininess'])
            add(g.vmath('SCALE', tuple(ks_ls), scale=g.math('MULTIPLY', gate, S)))
    shader = None
    if acc is not None:
        em = g.nodes.new('ShaderNodeEmission')
        g.links.new(acc, em.inputs['Color'])
        em.inputs['Strength'].default_value = 1.0
        shader = em.outputs[0]
    finish(g, mat, shader)
    return mat


def coverage_material(name, index, count):
    """Red 1 wherever an object is hit (the comparison's silhouette mask), green (i + 1) / (n + 1)
    on object i of n (its occlusion boundaries), blue the eye-space depth over the encoded range
    (which surface the pixel shows)."""
    mat = new_material(name)
    g = Nodes(mat.node_tree)
    cd = SCENE['coverage_depth']
    geo = g.nodes.new('ShaderNodeNewGeometry')
    depth = g.math('DIVIDE', g.vmath('DOT_PRODUCT', g.vmath('SUBTRACT', geo.outputs['Position'], tuple(cd['eye'])),
                                     tuple(cd['forward'])), cd['range'])
    rgb = g.nodes.new('ShaderNodeCombineXYZ')
    rgb.inputs[0].default_value = 1.0
    rgb.inputs[1].default_value = (index + 1.0) / (count + 1.0)
    g.links.new(depth, rgb.inputs[2])
    em = g.nodes.new('ShaderNodeEmission')
    g.links.new(rgb.outputs[0], em.inputs['Color'])
    em.inputs['Strength'].default_value = 1.0
    finish(g, mat, em.outputs[0])
    return mat


def geometric_normal_material(m):
    mat = new_material(m['name'])
    g = Nodes(mat.node_tree)
    geo = g.nodes.new('ShaderNodeNewGeometry')
    em = g.nodes.new('ShaderNodeEmission')
    g.links.new(g.vmath('MULTIPLY_ADD', geo.outputs['True Normal'], (0.5, 0.5, 0.5), c=(0.5, 0.5, 0.5)), em.inputs['Color'])
    em.inputs['Strength'].default_value = 1.0
    finish(g, mat, em.outputs[0])
    return mat


def physical_material(m, pass_name):
    """Diffuse BSDF (Lambert, albedo kd), Glossy BSDF (Ashikhmin-Shirley, colour ks, roughness
    from the shininess) and an Emission of ke + ka La, each on the same shading normal."""
    mat = new_material(m['name'])
    g = Nodes(mat.node_tree)
    geo, n, v = shading_normal(g)
    shader = None
    if pass_name in ('all', 'diffuse') and any(m['kd']):
        bsdf = g.nodes.new('ShaderNodeBsdfDiffuse')
        bsdf.inputs['Color'].default_value = tuple(m['kd']) + (1.0,)
        bsdf.inputs['Roughness'].default_value = 0.0  # 0: Lambert (Oren-Nayar otherwise)
        g.links.new(n, bsdf.inputs['Normal'])
        shader = add_shader(g, shader, bsdf.outputs[0])
    if pass_name in ('all', 'specular') and any(m['ks']):
        bsdf = g.nodes.new('ShaderNodeBsdfGlossy')
        bsdf.distribution = 'ASHIKHMIN_SHIRLEY'
        bsdf.inputs['Color'].default_value = tuple(m['ks']) + (1.0,)
        bsdf.inputs['Roughness'].default_value = m['roughness']
        g.links.new(n, bsdf.inputs['Normal'])
        shader = add_shader(g, shader, bsdf.outputs[0])
    if pass_name in ('all', 'ambient') and any(m['ambient']):
        em = g.nodes.new('ShaderNodeEmission')
        em.inputs['Color'].default_value = tuple(m['ambient']) + (1.0,)
        em.inputs['Strength'].default_value = 1.0
        shader = add_shader(g, shader, em.outputs[0])
    finish(g, mat, shader)
    return mat


def frame_matrix(z_axis, origin):
    """A world matrix whose local -Z is -z_axis... i.e. local +Z = z_axis (unit), at origin."""
    z = z_axis
    helper = (1.0, 0.0, 0.0) if abs(z[0]) < 0.9 else (0.0, 1.0, 0.0)
    x = (helper[1] * z[2] - helper[2] * z[1], helper[2] * z[0] - helper[0] * z[2], helper[0] * z[1] - helper[1] * z[0])
    xl = math.sqrt(sum(c * c for c in x))
    x = tuple(c / xl for c in x)
    y = (z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0])
    return ((x[0], y[0], z[0], origin[0]), (x[1], y[1], z[1], origin[1]),
            (x[2], y[2], z[2], origin[2]), (0.0, 0.0, 0.0, 1.0))


def physical_light(scene, light, colour, role):
    """One Blender light for one role ('diffuse' or 'specular') of a phongref light: colour Ld or
    Ls as colour / m times power m, the other BSDF kind made blind to it."""
    m = max(colour)
    if m <= 0:
        return
    kind = light['type']
    data = bpy.data.lights.new('%s.%s' % (light['name'], role), 'SUN' if kind == 'directional' else
                               ('SPOT' if kind == 'spot' else 'POINT'))
    data.color = tuple(c / m for c in colour)
    data.cycles.cast_shadow = False
    data.cycles.use_multiple_importance_sampling = False
    if kind == 'directional':
        data.energy = SUN_STRENGTH * m
        data.angle = 0.0
        matrix = frame_matrix(tuple(-x for x in light['direction']), (0.0, 0.0, 0.0))
    else:
        data.energy = POINT_POWER * m
        data.shadow_soft_size = 0.0
        if kind == 'spot':
            data.spot_size = min(2.0 * light['cutoff'], PI)
            data.spot_blend = 0.0
            data.show_cone = False
            matrix = frame_matrix(tuple(-x for x in light['direction']), light['position'])
        else:
            matrix = frame_matrix((0.0, 0.0, 1.0), light['position'])
        # OpenGL attenuation through the light's own shader (docs/blender.md, "OpenGL attenuation:
        # Light Falloff node"): the Light Falloff node's Constant
        # output is strength * d^2, which cancels Cycles' inverse square law; dividing by
        # a + b d + c d^2 (d from Linear = strength * d with strength 1) leaves phongref's att.
        data.use_nodes = True
        t = data.node_tree
        g = Nodes(t)
        emission = t.nodes.get('Emission')
        falloff = t.nodes.new('ShaderNodeLightFalloff')
        falloff.inputs['Strength'].default_value = 1.0
        falloff.inputs['Smooth'].default_value = 0.0
        a, b, c = light['attenuation']
        strength = falloff.outputs['Constant']
        if (a, b, c) != (1.0, 0.0, 0.0):
            d = falloff.outputs['Linear']
            strength = g.math('DIVIDE', strength, g.math('MULTIPLY_ADD', d, g.math('MULTIPLY_ADD', d, c, b), a))
        if kind == 'spot' and light['exponent_extra'] != 0:
            # Cycles' spot already multiplies by cos(angle to the axis) inside the cone (measured,
            # docs/blender.md, "Spot light"); the rest of max(-l.s, 0)^exponent comes from the emission
            # direction: the Normal of Texture Coordinate is the light-space direction of the
            # emitted ray, whose -z is the cosine to the spot axis.
            tc = t.nodes.new('ShaderNodeTexCoord')
            sep = t.nodes.new('ShaderNodeSeparateXYZ')
            t.links.new(tc.outputs['Normal'], sep.inputs[0])
            cosine = g.math('MAXIMUM', g.math('MULTIPLY', sep.outputs[2], -1.0), 0.0)
            strength = g.math('MULTIPLY', strength, g.math('POWER', cosine, light['exponent_extra']))
        t.links.new(strength, emission.inputs['Strength'])
    ob = bpy.data.objects.new(data.name, data)
    ob.rotation_mode = 'QUATERNION'  # as the camera's: no Euler gimbal lock for any direction
    ob.matrix_world = Matrix(matrix)
    if role == 'diffuse':
        ob.visible_glossy = False
    else:
        ob.visible_diffuse = False
    scene.collection.objects.link(ob)


def build_meshes(scene, materials, per_mesh=False):
    for index, mesh in enumerate(SCENE['meshes']):
        positions, normals, triangles = mesh['positions'], mesh['normals'], mesh['triangles']
        nv, nt = len(positions) // 3, len(triangles) // 3
        me = bpy.data.meshes.new(mesh['name'])
        me.vertices.add(nv)
        me.vertices.foreach_set('co', positions)
        me.loops.add(3 * nt)
        me.loops.foreach_set('vertex_index', triangles)
        me.polygons.add(nt)
        me.polygons.foreach_set('loop_start', range(0, 3 * nt, 3))
        me.polygons.foreach_set('loop_total', [3] * nt)
        me.update(calc_edges=True)
        me.polygons.foreach_set('use_smooth', [True] * nt)
        # The rasteriser's normals, exactly: a float attribute the shaders read and renormalise
        # (custom split normals are stored compressed), and as custom normals for the viewport.
        attr = me.attributes.new('phongref_normal', 'FLOAT_VECTOR', 'POINT')
        attr.data.foreach_set('vector', normals)
        me.use_auto_smooth = True
        me.normals_split_custom_set_from_vertices([tuple(normals[3 * i:3 * i + 3]) for i in range(nv)])
        me.materials.append(materials[index if per_mesh else mesh['material']])
        ob = bpy.data.objects.new(mesh['name'], me)
        ob.visible_shadow = False
        ob['phongref_token'] = TOKEN
        scene.collection.objects.link(ob)
        _meshes.append(ob)


def reuse_meshes(meshes, materials, per_mesh=False):
    for index, (mesh, ob) in enumerate(zip(SCENE['meshes'], meshes)):
        ob.data.materials.clear()
        ob.data.materials.append(materials[index if per_mesh else mesh['material']])


def build(pass_name='all', light_index=-1):
    meshes = cached_meshes()
    keep = set(meshes or ()) | set(ob.data for ob in meshes or ())
    if not meshes:
        _meshes.clear()
    clear_data(keep)
    scene = bpy.context.scene
    for ob in list(scene.collection.objects):
        if ob not in keep:
            scene.collection.objects.unlink(ob)
    for child in list(scene.collection.children):
        scene.collection.children.unlink(child)
    lights = [l for l in SCENE['lights'] if light_index < 0 or l['index'] == light_index]
    if pass_name == 'coverage':
        count = len(SCENE['meshes'])
        materials = [coverage_material('coverage%d' % i, i, count) for i in range(count)]
    elif pass_name == 'geometric_normal':
        materials = [geometric_normal_material(m) for m in SCENE['materials']]
    elif SCENE['mode'] == 'exact':
        materials = [exact_material(m, pass_name, lights) for m in SCENE['materials']]
    else:
        materials = [physical_material(m, pass_name) for m in SCENE['materials']]
        for light in lights:
            if pass_name in ('all', 'diffuse'):
                physical_light(scene, light, light['Ld'], 'diffuse')
            if pass_name in ('all', 'specular'):
                physical_light(scene, light, light['Ls'], 'specular')
    build_camera(scene)
    if meshes:
        reuse_meshes(meshes, materials, per_mesh=pass_name == 'coverage')
    else:
        build_meshes(scene, materials, per_mesh=pass_name == 'coverage')
    return scene


def run(output, samples=1, pass_name='all', light=-1):
    """Builds the scene (replacing whatever the file held) and renders it to `output` (EXR)."""
    if pass_name not in PASSES:
        raise ValueError('--pass must be one of ' + ', '.join(PASSES))
    if samples < 1:
        raise ValueError('--samples must be at least 1')
    start = time.monotonic()
    scene = build(pass_name, light)
    setup_render(scene, samples)
    bpy.ops.render.render(write_still=False)
    # save_render writes exactly this path (render.filepath would expand '#' and add extensions).
    bpy.data.images['Render Result'].save_render(filepath=output, scene=scene)
    return time.monotonic() - start


def main():
    import argparse
    argv = sys.argv[sys.argv.index('--') + 1:] if '--' in sys.argv else []
    parser = argparse.ArgumentParser(prog='blender -b --factory-startup --python-exit-code 1 --python SCRIPT --')
    parser.add_argument('--output', default='render.exr', help='linear float EXR to write')
    parser.add_argument('--samples', type=int, default=1, help='Cycles samples per pixel')
    parser.add_argument('--pass', dest='pass_name', default='all', choices=PASSES)
    parser.add_argument('--light', type=int, default=-1, help='only this light (index)')
    args = parser.parse_args(argv)
    seconds = run(bpy.path.abspath(args.output), args.samples, args.pass_name, args.light)
    print('phongref: wrote %s in %.3f s' % (args.output, seconds))


if __name__ == '__main__':
    main()
)PYTHON"
