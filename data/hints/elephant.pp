<!DOCTYPE PickedPoints>
<!-- CGAL's elephant (libcgal-demo elephant.off): rearing with a foreleg lifted, its trunk
     raised and curled, its tail short against the body; no template fits it plausibly alone.
     These pin the snout on the trunk's tip, the head joint in the skull, and the chest and
     pelvis (it faces +X). -->
<PickedPoints>
 <DocumentData>
  <DataFileName name="elephant.off"/>
 </DocumentData>
 <point x="0.215" y="0.459" z="0.082" name="snout" active="1"/>
 <point x="0.22" y="0.08" z="0.0" name="head" active="1"/>
 <point x="0.13" y="-0.17" z="-0.07" name="chest" active="1"/>
 <point x="-0.11" y="-0.17" z="-0.065" name="pelvis" active="1"/>
</PickedPoints>
