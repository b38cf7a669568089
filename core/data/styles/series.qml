<!DOCTYPE qgis PUBLIC 'http://mrcc.com/qgis.dtd' 'SYSTEM'>
<!-- profileshift epochs: one point per benchmark and epoch at the reference position,
     labelled with the id, the epoch and the cumulative horizontal shift (mm).  A ring
     without fill, labelled above the point, so that the velocities layer at the same
     points (filled, labelled below) shows whichever of the two QGIS loads on top.
     Temporal (QGIS 3.22, as QgsVectorLayerTemporalProperties writes it): mode 2,
     ModeFeatureDateTimeStartAndEndFromFields, from "date" (the epoch) to "next_date"
     (the next epoch; empty for the last, which stays on), begin included, end
     excluded (limitMode 0): every frame of the temporal controller shows each
     benchmark once, at its latest epoch. -->
<qgis version="3.22.0" styleCategories="Symbology|Labeling|Temporal" labelsEnabled="1">
  <renderer-v2 type="singleSymbol" symbollevels="0" enableorderby="0" forceraster="0">
    <symbols>
      <symbol type="marker" name="0" alpha="1" clip_to_extent="1" force_rhr="0">
        <layer class="SimpleMarker" pass="0" locked="0" enabled="1">
          <prop k="name" v="circle"/>
          <prop k="color" v="255,255,255,0"/>
          <prop k="outline_color" v="20,20,20,255"/>
          <prop k="outline_style" v="solid"/>
          <prop k="outline_width" v="0.3"/>
          <prop k="outline_width_unit" v="MM"/>
          <prop k="size" v="2.6"/>
          <prop k="size_unit" v="MM"/>
          <prop k="angle" v="0"/>
          <prop k="joinstyle" v="miter"/>
          <prop k="scale_method" v="diameter"/>
          <prop k="horizontal_anchor_point" v="1"/>
          <prop k="vertical_anchor_point" v="1"/>
        </layer>
      </symbol>
    </symbols>
    <rotation/>
    <sizescale/>
  </renderer-v2>
  <labeling type="simple">
    <settings calloutType="simple">
      <text-style fieldName="&quot;id&quot; || ' ' || &quot;epoch&quot; || coalesce(': ' || format_number(&quot;d_horizontal_mm&quot;, 1) || ' mm', '')" isExpression="1" fontFamily="Sans Serif" namedStyle="Regular" fontSize="8" fontSizeUnit="Point" textColor="0,0,0,255" textOpacity="1" multilineHeight="1">
        <text-buffer bufferDraw="1" bufferSize="0.8" bufferSizeUnits="MM" bufferColor="255,255,255,255" bufferOpacity="0.85" bufferNoFill="1" bufferJoinStyle="128"/>
      </text-style>
      <text-format wrapChar="" multilineAlign="0" plussign="0" reverseDirectionSymbol="0" leftDirectionSymbol="&lt;" rightDirectionSymbol=">" addDirectionSymbol="0" formatNumbers="0" decimals="3"/>
      <placement placement="6" predefinedPositionOrder="TR,TL,T,R,L,BR,BL,TSR" dist="1.2" distUnits="MM" priority="5" offsetType="0"/>
      <rendering scaleVisibility="0" obstacle="1" fontLimitPixelSize="0" upsidedownLabels="0" displayAll="1" maxNumLabels="2000" limitNumLabels="0" mergeLines="0" drawLabels="1" minFeatureSize="0" labelPerPart="0" zIndex="1"/>
    </settings>
  </labeling>
  <temporal enabled="1" mode="2" startField="date" endField="next_date" accumulate="0" limitMode="0" durationField="" durationUnit="min" fixedDuration="0" startExpression="" endExpression="">
    <fixedRange>
      <start></start>
      <end></end>
    </fixedRange>
  </temporal>
  <layerGeometryType>0</layerGeometryType>
</qgis>
