<!DOCTYPE qgis PUBLIC 'http://mrcc.com/qgis.dtd' 'SYSTEM'>
<!-- profileshift epochs: exaggerated cumulative shift vectors (reference position to
     position + exaggeration x cumulative shift), one per benchmark and epoch, arrows
     graduated by the cumulative horizontal shift (mm).  The class breaks are defaults;
     the GeoPackage writer fits them to the data of all epochs (core/styles.py).
     Temporal (QGIS 3.22, as QgsVectorLayerTemporalProperties writes it): mode 2,
     ModeFeatureDateTimeStartAndEndFromFields, from "date" (the epoch) to "next_date"
     (the next epoch; empty for the last, which stays on), begin included, end
     excluded (limitMode 0): every frame of the temporal controller shows each
     benchmark once, at its latest epoch. -->
<qgis version="3.22.0" styleCategories="Symbology|Labeling|Temporal" labelsEnabled="0">
  <renderer-v2 type="graduatedSymbol" attr="d_horizontal_mm" graduatedMethod="GraduatedColor" symbollevels="0" enableorderby="0" forceraster="0">
    <ranges>
      <range lower="0" upper="10" symbol="0" label="0 - 10 mm" render="true"/>
      <range lower="10" upper="20" symbol="1" label="10 - 20 mm" render="true"/>
      <range lower="20" upper="50" symbol="2" label="20 - 50 mm" render="true"/>
      <range lower="50" upper="100" symbol="3" label="50 - 100 mm" render="true"/>
      <range lower="100" upper="1000000" symbol="4" label="&gt; 100 mm" render="true"/>
    </ranges>
    <symbols>
      <symbol type="line" name="0" alpha="1" clip_to_extent="1" force_rhr="0">
        <layer class="ArrowLine" pass="0" locked="0" enabled="1">
          <prop k="arrow_start_width" v="0.5"/>
          <prop k="arrow_start_width_unit" v="MM"/>
          <prop k="arrow_type" v="0"/>
          <prop k="arrow_width" v="0.5"/>
          <prop k="arrow_width_unit" v="MM"/>
          <prop k="head_length" v="2.2"/>
          <prop k="head_length_unit" v="MM"/>
          <prop k="head_thickness" v="1.3"/>
          <prop k="head_thickness_unit" v="MM"/>
          <prop k="head_type" v="0"/>
          <prop k="is_curved" v="0"/>
          <prop k="is_repeated" v="0"/>
          <prop k="offset" v="0"/>
          <prop k="offset_unit" v="MM"/>
          <symbol type="fill" name="@0@0" alpha="1" clip_to_extent="1" force_rhr="0">
            <layer class="SimpleFill" pass="0" locked="0" enabled="1">
              <prop k="color" v="254,217,118,255"/>
              <prop k="style" v="solid"/>
              <prop k="outline_color" v="90,60,20,255"/>
              <prop k="outline_style" v="solid"/>
              <prop k="outline_width" v="0.1"/>
              <prop k="outline_width_unit" v="MM"/>
            </layer>
          </symbol>
        </layer>
      </symbol>
      <symbol type="line" name="1" alpha="1" clip_to_extent="1" force_rhr="0">
        <layer class="ArrowLine" pass="0" locked="0" enabled="1">
          <prop k="arrow_start_width" v="0.6"/>
          <prop k="arrow_start_width_unit" v="MM"/>
          <prop k="arrow_type" v="0"/>
          <prop k="arrow_width" v="0.6"/>
          <prop k="arrow_width_unit" v="MM"/>
          <prop k="head_length" v="2.4"/>
          <prop k="head_length_unit" v="MM"/>
          <prop k="head_thickness" v="1.4"/>
          <prop k="head_thickness_unit" v="MM"/>
          <prop k="head_type" v="0"/>
          <prop k="is_curved" v="0"/>
          <prop k="is_repeated" v="0"/>
          <prop k="offset" v="0"/>
          <prop k="offset_unit" v="MM"/>
          <symbol type="fill" name="@1@0" alpha="1" clip_to_extent="1" force_rhr="0">
            <layer class="SimpleFill" pass="0" locked="0" enabled="1">
              <prop k="color" v="254,178,76,255"/>
              <prop k="style" v="solid"/>
              <prop k="outline_color" v="90,60,20,255"/>
              <prop k="outline_style" v="solid"/>
              <prop k="outline_width" v="0.1"/>
              <prop k="outline_width_unit" v="MM"/>
            </layer>
          </symbol>
        </layer>
      </symbol>
      <symbol type="line" name="2" alpha="1" clip_to_extent="1" force_rhr="0">
        <layer class="ArrowLine" pass="0" locked="0" enabled="1">
          <prop k="arrow_start_width" v="0.7"/>
          <prop k="arrow_start_width_unit" v="MM"/>
          <prop k="arrow_type" v="0"/>
          <prop k="arrow_width" v="0.7"/>
          <prop k="arrow_width_unit" v="MM"/>
          <prop k="head_length" v="2.6"/>
          <prop k="head_length_unit" v="MM"/>
          <prop k="head_thickness" v="1.5"/>
          <prop k="head_thickness_unit" v="MM"/>
          <prop k="head_type" v="0"/>
          <prop k="is_curved" v="0"/>
          <prop k="is_repeated" v="0"/>
          <prop k="offset" v="0"/>
          <prop k="offset_unit" v="MM"/>
          <symbol type="fill" name="@2@0" alpha="1" clip_to_extent="1" force_rhr="0">
            <layer class="SimpleFill" pass="0" locked="0" enabled="1">
              <prop k="color" v="253,141,60,255"/>
              <prop k="style" v="solid"/>
              <prop k="outline_color" v="90,40,20,255"/>
              <prop k="outline_style" v="solid"/>
              <prop k="outline_width" v="0.1"/>
              <prop k="outline_width_unit" v="MM"/>
            </layer>
          </symbol>
        </layer>
      </symbol>
      <symbol type="line" name="3" alpha="1" clip_to_extent="1" force_rhr="0">
        <layer class="ArrowLine" pass="0" locked="0" enabled="1">
          <prop k="arrow_start_width" v="0.8"/>
          <prop k="arrow_start_width_unit" v="MM"/>
          <prop k="arrow_type" v="0"/>
          <prop k="arrow_width" v="0.8"/>
          <prop k="arrow_width_unit" v="MM"/>
          <prop k="head_length" v="2.8"/>
          <prop k="head_length_unit" v="MM"/>
          <prop k="head_thickness" v="1.6"/>
          <prop k="head_thickness_unit" v="MM"/>
          <prop k="head_type" v="0"/>
          <prop k="is_curved" v="0"/>
          <prop k="is_repeated" v="0"/>
          <prop k="offset" v="0"/>
          <prop k="offset_unit" v="MM"/>
          <symbol type="fill" name="@3@0" alpha="1" clip_to_extent="1" force_rhr="0">
            <layer class="SimpleFill" pass="0" locked="0" enabled="1">
              <prop k="color" v="240,59,32,255"/>
              <prop k="style" v="solid"/>
              <prop k="outline_color" v="80,20,10,255"/>
              <prop k="outline_style" v="solid"/>
              <prop k="outline_width" v="0.1"/>
              <prop k="outline_width_unit" v="MM"/>
            </layer>
          </symbol>
        </layer>
      </symbol>
      <symbol type="line" name="4" alpha="1" clip_to_extent="1" force_rhr="0">
        <layer class="ArrowLine" pass="0" locked="0" enabled="1">
          <prop k="arrow_start_width" v="0.9"/>
          <prop k="arrow_start_width_unit" v="MM"/>
          <prop k="arrow_type" v="0"/>
          <prop k="arrow_width" v="0.9"/>
          <prop k="arrow_width_unit" v="MM"/>
          <prop k="head_length" v="3"/>
          <prop k="head_length_unit" v="MM"/>
          <prop k="head_thickness" v="1.7"/>
          <prop k="head_thickness_unit" v="MM"/>
          <prop k="head_type" v="0"/>
          <prop k="is_curved" v="0"/>
          <prop k="is_repeated" v="0"/>
          <prop k="offset" v="0"/>
          <prop k="offset_unit" v="MM"/>
          <symbol type="fill" name="@4@0" alpha="1" clip_to_extent="1" force_rhr="0">
            <layer class="SimpleFill" pass="0" locked="0" enabled="1">
              <prop k="color" v="189,0,38,255"/>
              <prop k="style" v="solid"/>
              <prop k="outline_color" v="60,0,10,255"/>
              <prop k="outline_style" v="solid"/>
              <prop k="outline_width" v="0.1"/>
              <prop k="outline_width_unit" v="MM"/>
            </layer>
          </symbol>
        </layer>
      </symbol>
    </symbols>
    <mode name="manual"/>
    <symmetricMode enabled="0" symmetryPoint="0" astride="0"/>
    <rotation/>
    <sizescale/>
    <labelformat format="%1 - %2 mm" decimalplaces="1" trimtrailingzeroes="1"/>
  </renderer-v2>
  <temporal enabled="1" mode="2" startField="date" endField="next_date" accumulate="0" limitMode="0" durationField="" durationUnit="min" fixedDuration="0" startExpression="" endExpression="">
    <fixedRange>
      <start></start>
      <end></end>
    </fixedRange>
  </temporal>
  <layerGeometryType>1</layerGeometryType>
</qgis>
