<?xml version="1.0"?>
<!-- Outdoors under an environment map: a rotated, scaled EXR sky with a bright sun texel,
     a PLY model with face normals, a thin dielectric pane, a sphere, a disk. -->
<scene version="3.0.0">
    <integrator type="path">
        <integer name="max_depth" value="6"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="45"/>
        <string name="fov_axis" value="smaller"/>
        <transform name="to_world">
            <lookat origin="0, 1.3, 3.4" target="0, -0.1, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="64"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="48"/>
            <integer name="height" value="40"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <emitter type="envmap">
        <string name="filename" value="sky.exr"/>
        <float name="scale" value="1.5"/>
        <transform name="to_world">
            <rotate y="1" angle="60"/>
        </transform>
    </emitter>
    <shape type="disk">
        <transform name="to_world">
            <scale value="2.5"/>
            <rotate x="1" angle="-90"/>
            <translate y="-0.5"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.55, 0.5, 0.45"/>
        </bsdf>
    </shape>
    <shape type="ply">
        <string name="filename" value="pyramid.ply"/>
        <boolean name="face_normals" value="true"/>
        <transform name="to_world">
            <scale value="0.6"/>
            <rotate y="1" angle="20"/>
            <translate x="-0.6" y="-0.5" z="-0.2"/>
        </transform>
        <bsdf type="plastic">
            <rgb name="diffuse_reflectance" value="0.7, 0.3, 0.2"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.5" y="-0.1" z="-0.4"/>
        <float name="radius" value="0.4"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.3, 0.5, 0.8"/>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.35" y="0.4"/>
            <rotate y="1" angle="-25"/>
            <translate x="0.45" y="-0.1" z="0.6"/>
        </transform>
        <bsdf type="thindielectric">
            <float name="int_ior" value="1.5"/>
        </bsdf>
    </shape>
</scene>
