<!DOCTYPE qgis PUBLIC 'http://mrcc.com/qgis.dtd' 'SYSTEM'>
<!-- profileshift: partial alignments, station S to target O, dashed, labelled with
     their id, ground length and grid azimuth. -->
<qgis version="3.22.0" styleCategories="Symbology|Labeling" labelsEnabled="1">
  <renderer-v2 type="singleSymbol" symbollevels="0" enableorderby="0" forceraster="0">
    <symbols>
      <symbol type="line" name="0" alpha="1" clip_to_extent="1" force_rhr="0">
        <layer class="SimpleLine" pass="0" locked="0" enabled="1">
          <prop k="line_color" v="60,60,60,255"/>
          <prop k="line_style" v="dash"/>
          <prop k="line_width" v="0.4"/>
          <prop k="line_width_unit" v="MM"/>
          <prop k="capstyle" v="square"/>
          <prop k="joinstyle" v="bevel"/>
          <prop k="offset" v="0"/>
          <prop k="offset_unit" v="MM"/>
        </layer>
      </symbol>
    </symbols>
    <rotation/>
    <sizescale/>
  </renderer-v2>
  <labeling type="simple">
    <settings calloutType="simple">
      <text-style fieldName="&quot;id&quot; || '  ' || format_number(&quot;length_m&quot;, 1) || ' m, ' || format_number(&quot;azimuth_deg&quot;, 2) || '°'" isExpression="1" fontFamily="Sans Serif" namedStyle="Italic" fontItalic="1" fontSize="8" fontSizeUnit="Point" textColor="60,60,60,255" textOpacity="1" multilineHeight="1">
        <text-buffer bufferDraw="1" bufferSize="0.8" bufferSizeUnits="MM" bufferColor="255,255,255,255" bufferOpacity="0.8" bufferNoFill="1" bufferJoinStyle="128"/>
      </text-style>
      <text-format wrapChar="" multilineAlign="0" plussign="0" reverseDirectionSymbol="0" leftDirectionSymbol="&lt;" rightDirectionSymbol=">" addDirectionSymbol="0" formatNumbers="0" decimals="3"/>
      <placement placement="2" placementFlags="10" dist="1" distUnits="MM" repeatDistance="0" priority="5" overrunDistance="0" overrunDistanceUnit="MM"/>
      <rendering scaleVisibility="0" obstacle="1" fontLimitPixelSize="0" upsidedownLabels="0" displayAll="0" maxNumLabels="2000" limitNumLabels="0" mergeLines="0" drawLabels="1" minFeatureSize="0" labelPerPart="0" zIndex="0"/>
    </settings>
  </labeling>
  <layerGeometryType>1</layerGeometryType>
</qgis>
