<?xml version="1.0"?>
<!-- A uniform sky (the constant emitter) over a textured sphere, a two-sided sheet and a
     backdrop (so that no 8x8 block sees only the sky, whose pixels have no noise). -->
<scene version="3.0.0">
    <integrator type="path">
        <integer name="max_depth" value="8"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="35"/>
        <string name="fov_axis" value="y"/>
        <transform name="to_world">
            <rotate y="1" angle="180"/>
            <translate x="0" y="0.3" z="4"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="64"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="40"/>
            <integer name="height" value="48"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <emitter type="constant">
        <rgb name="radiance" value="0.8, 0.9, 1.0"/>
    </emitter>
    <shape type="sphere">
        <float name="radius" value="0.7"/>
        <transform name="to_world">
            <rotate x="1" angle="-70"/>
            <translate y="0.4"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="checker.png"/>
                <string name="wrap_mode" value="mirror"/>
            </texture>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <boolean name="flip_normals" value="true"/>
        <transform name="to_world">
            <scale value="1.5"/>
            <rotate x="1" angle="90"/>
            <translate y="-0.4"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.6, 0.6, 0.55"/>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="3"/>
            <translate z="-1.5"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.45, 0.4, 0.35"/>
        </bsdf>
    </shape>
</scene>
