<?xml version="1.0" encoding="utf-8"?>
<!-- A Cornell-like box with a textured floor: every BSDF of the subset that a closed box
     needs, rectangles placed by composed transforms, an OBJ with texture coordinates. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="depth" value="8"/>
    <include filename="box-materials.xml"/>

    <integrator type="path">
        <integer name="max_depth" value="$depth"/>
        <integer name="rr_depth" value="5"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="40"/>
        <string name="fov_axis" value="x"/>
        <transform name="to_world">
            <lookat origin="0, 0, 3.6" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="48"/>
            <integer name="height" value="48"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <shape type="rectangle">
        <transform name="to_world">
            <translate z="-1"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="90"/>
            <translate y="1"/>
        </transform>
        <ref id="white"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <rotate y="1" angle="90"/>
            <translate x="-1"/>
        </transform>
        <ref id="red"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <matrix value="0 0 -1 1  0 1 0 0  1 0 0 0  0 0 0 1"/>
        </transform>
        <ref id="green"/>
    </shape>

    <!-- The floor: an OBJ quad whose texture coordinates repeat the checker twice. -->
    <shape type="obj">
        <string name="filename" value="floor.obj"/>
        <bsdf type="diffuse">
            <ref name="reflectance" id="checker"/>
        </bsdf>
    </shape>

    <!-- The light, facing down. -->
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.3" y="0.3"/>
            <rotate x="1" angle="90"/>
            <translate y="0.99"/>
        </transform>
        <ref id="white"/>
        <emitter type="area">
            <rgb name="radiance" value="14, 12, 9"/>
        </emitter>
    </shape>

    <shape type="cube">
        <transform name="to_world">
            <scale value="0.3"/>
            <rotate y="1" angle="30"/>
            <translate x="-0.4" y="-0.7" z="-0.25"/>
        </transform>
        <bsdf type="plastic">
            <rgb name="diffuse_reflectance" value="0.2, 0.6, 0.3"/>
            <float name="int_ior" value="1.5"/>
        </bsdf>
    </shape>

    <shape type="sphere">
        <point name="center" x="0.45" y="-0.65" z="0.1"/>
        <float name="radius" value="0.35"/>
        <bsdf type="roughconductor">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.2"/>
            <rgb name="specular_reflectance" value="0.9, 0.75, 0.5"/>
        </bsdf>
    </shape>

    <!-- A small mirror on the left wall. -->
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.3"/>
            <rotate y="1" angle="90"/>
            <translate x="-0.99" y="0.25" z="-0.3"/>
        </transform>
        <bsdf type="conductor"/>
    </shape>

    <!-- A panel turned away from the camera: its back is seen, lit because two-sided. -->
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.22"/>
            <rotate y="1" angle="160"/>
            <translate x="0.35" y="0.35" z="-0.55"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.8, 0.75, 0.2"/>
            </bsdf>
        </bsdf>
    </shape>
</scene>
