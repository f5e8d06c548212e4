#version 330 core
// Lab 4, the per-vertex-lighting student's fragment shader: the interpolated terms.
// (tests/llvmpipe/student_shaders; shader_students.h)

in vec3 v_ambient;
in vec3 v_diffuse;
in vec3 v_specular;

out vec4 frag_color;

uniform int u_pass;

void main()
{
    vec3 colour = v_ambient + v_diffuse + v_specular;
    if (u_pass == 1) colour = v_ambient;
    if (u_pass == 2) colour = v_diffuse;
    if (u_pass == 3) colour = v_specular;
    frag_color = vec4(colour, 1.0);
}
