<?xml version="1.0"?>
<!-- Glass and textures under an 8-bit sky: the sensor as a matrix with the diagonal field
     of view, a smooth dielectric with named indices, meshes without normals (smoothed by
     the reference's vertex normals), an ASCII PLY with normals and texture coordinates
     beyond [0, 1] (a JPEG with the clamp wrap), an EXR texture on plastic, raw 8-bit
     values, the nonlinear plastic, equal alpha_u/alpha_v, uniform spectra and floats. -->
<scene version="3.0.0">
    <integrator type="path">
        <integer name="max_depth" value="10"/>
        <integer name="rr_depth" value="3"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="55"/>
        <string name="fov_axis" value="diagonal"/>
        <transform name="to_world">
            <matrix value="-0.9981685 -0.01831181 -0.057657 0.2  0 0.9530861 -0.3026993 0.9  0.06049506 -0.3021449 -0.9513406 3.3  0 0 0 1"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="64"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="48"/>
            <integer name="height" value="36"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <emitter type="envmap">
        <string name="filename" value="dusk.png"/>
        <float name="scale" value="2"/>
    </emitter>

    <shape type="ply">
        <string name="filename" value="ground.ply"/>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="wood.jpg"/>
                <string name="wrap_mode" value="clamp"/>
            </texture>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="0.4" y="-0.1" z="0.25"/>
        <float name="radius" value="0.4"/>
        <bsdf type="dielectric">
            <string name="int_ior" value="bk7"/>
            <string name="ext_ior" value="air"/>
        </bsdf>
    </shape>

    <shape type="obj">
        <string name="filename" value="ico.obj"/>
        <transform name="to_world">
            <scale value="0.13"/>
            <translate x="-0.5" y="-0.25" z="0.4"/>
        </transform>
        <bsdf type="plastic">
            <rgb name="diffuse_reflectance" value="0.2, 0.35, 0.8"/>
            <boolean name="nonlinear" value="true"/>
        </bsdf>
    </shape>

    <shape type="ply">
        <string name="filename" value="pyramid.ply"/>
        <transform name="to_world">
            <scale value="0.45"/>
            <rotate y="1" angle="-15"/>
            <translate x="-0.2" y="-0.5" z="-0.55"/>
        </transform>
        <bsdf type="roughconductor">
            <string name="distribution" value="ggx"/>
            <float name="alpha_u" value="0.25"/>
            <float name="alpha_v" value="0.25"/>
            <spectrum name="specular_reflectance" value="0.85"/>
        </bsdf>
    </shape>

    <shape type="rectangle">
        <transform name="to_world">
            <scale x="1.2" y="0.6"/>
            <translate y="0.1" z="-1.2"/>
        </transform>
        <bsdf type="plastic">
            <texture type="bitmap" name="diffuse_reflectance">
                <string name="filename" value="marble.exr"/>
            </texture>
            <float name="int_ior" value="1.6"/>
        </bsdf>
    </shape>

    <shape type="cube">
        <transform name="to_world">
            <scale value="0.16"/>
            <rotate y="1" angle="35"/>
            <translate x="-0.85" y="-0.34" z="-0.7"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="checker.png"/>
                <boolean name="raw" value="true"/>
            </texture>
        </bsdf>
    </shape>

    <shape type="disk">
        <transform name="to_world">
            <scale value="0.25"/>
            <rotate x="1" angle="-90"/>
            <translate x="0.0" y="-0.49" z="0.9"/>
        </transform>
        <bsdf type="diffuse">
            <float name="reflectance" value="0.4"/>
        </bsdf>
    </shape>
</scene>
