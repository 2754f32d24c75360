<!DOCTYPE PickedPoints>
<!-- CGAL's bull (libcgal-demo bull.off): its head is lowered and turned aside, and the
     automatic skeleton takes a horn for the snout. These pin the snout on the muzzle and the
     head joint in the skull. -->
<PickedPoints>
 <DocumentData>
  <DataFileName name="bull.off"/>
 </DocumentData>
 <point x="-0.33" y="0.08" z="0.30" name="snout" active="1"/>
 <point x="-0.36" y="0.16" z="0.20" name="head" active="1"/>
</PickedPoints>
