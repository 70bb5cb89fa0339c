<scene version="3.0.0">
    <!-- Materials shared by reference (<ref id>), included from box.xml. -->
    <bsdf type="diffuse" id="white">
        <rgb name="reflectance" value="0.75, 0.75, 0.72"/>
    </bsdf>
    <bsdf type="diffuse" id="red">
        <rgb name="reflectance" value="0.63 0.07 0.05"/>
    </bsdf>
    <bsdf type="diffuse" id="green">
        <rgb name="reflectance" value="0.12 0.45 0.09"/>
    </bsdf>
    <texture type="bitmap" id="checker">
        <string name="filename" value="checker.png"/>
    </texture>
</scene>
