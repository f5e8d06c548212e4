#version 330 core
// Lab 4, fragment shader: ambient, diffuse and specular of every light, per pixel.
// (tests/llvmpipe/student_shaders: an independent student's correct pair, written from the
// hand-out and docs/shader-assignments.md; shader_students.h makes each mistake an edit of it.)

in vec3 v_position;
in vec3 v_normal;

out vec4 frag_color;

#define MAX_LIGHTS 8

struct Light {
    int type;               // 0 point, 1 directional, 2 spot
    vec3 La;
    vec3 Ld;
    vec3 Ls;
    vec3 position;
    vec3 direction;
    vec3 attenuation;       // a, b, c
    vec3 spot_direction;
    float spot_cutoff;      // degrees
    float spot_exponent;
};

struct Material {
    vec3 ka;
    vec3 kd;
    vec3 ks;
    vec3 ke;
    float shininess;
    int model;              // 0 Phong, 1 Blinn-Phong
};

uniform Light u_lights[MAX_LIGHTS];
uniform int u_light_count;
uniform Material u_material;
uniform vec3 u_ambient;
uniform vec3 u_eye;
uniform int u_pass;
uniform int u_pass_light;

void main()
{
    vec3 N = normalize(v_normal);
    vec3 V = normalize(u_eye - v_position);
    if (dot(N, V) < 0.0) N = -N;    // two-sided: light the side the camera sees

    vec3 ambientLight = u_ambient;
    vec3 diffuseSum = vec3(0.0);
    vec3 specularSum = vec3(0.0);
    float alpha = u_material.shininess;

    for (int i = 0; i < u_light_count; i++) {
        ambientLight += u_lights[i].La;
        if (u_pass_light != -1 && i != u_pass_light) continue;

        vec3 L;
        float attenuation = 1.0;
        if (u_lights[i].type == 1) {
            L = normalize(-u_lights[i].direction);
        } else {
            vec3 toLight = u_lights[i].position - v_position;
            float dist = length(toLight);
            L = normalize(toLight);
            vec3 k = u_lights[i].attenuation;
            attenuation = 1.0 / (k.x + k.y * dist + k.z * dist * dist);
            if (u_lights[i].type == 2) {
                float theta = dot(-L, normalize(u_lights[i].spot_direction));
                if (theta < cos(radians(u_lights[i].spot_cutoff))) continue;
                attenuation *= pow(max(theta, 0.0), u_lights[i].spot_exponent);
            }
        }

        float NdotL = max(dot(N, L), 0.0);
        vec3 diffuse = u_material.kd * u_lights[i].Ld * NdotL;

        float spec = 0.0;
        if (NdotL > 0.0) {
            if (u_material.model == 0) {
                vec3 R = reflect(-L, N);
                spec = pow(max(dot(R, V), 0.0), alpha);
            } else {
                vec3 H = normalize(L + V);
                spec = pow(max(dot(N, H), 0.0), alpha);
            }
        }
        vec3 specular = u_material.ks * u_lights[i].Ls * spec;

        diffuseSum += attenuation * diffuse;
        specularSum += attenuation * specular;
    }

    vec3 ambient = u_material.ke + u_material.ka * ambientLight;

    vec3 colour = ambient + diffuseSum + specularSum;
    if (u_pass == 1) colour = ambient;
    if (u_pass == 2) colour = diffuseSum;
    if (u_pass == 3) colour = specularSum;
    frag_color = vec4(colour, 1.0);
}
