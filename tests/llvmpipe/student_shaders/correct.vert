#version 330 core
// Lab 4, vertex shader: world-space position and normal for per-pixel lighting.
// (tests/llvmpipe/student_shaders: an independent student's correct pair, written from the
// hand-out and docs/shader-assignments.md; shader_students.h makes each mistake an edit of it.)

in vec3 a_position;
in vec3 a_normal;

uniform mat4 u_model;
uniform mat4 u_view;
uniform mat4 u_projection;
uniform mat3 u_normal_matrix;

out vec3 v_position;
out vec3 v_normal;

void main()
{
    vec4 world = u_model * vec4(a_position, 1.0);
    v_position = world.xyz;
    v_normal = u_normal_matrix * a_normal;
    gl_Position = u_projection * u_view * world;
}
