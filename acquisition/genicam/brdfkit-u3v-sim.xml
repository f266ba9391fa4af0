<?xml version="1.0" encoding="utf-8"?>
<!--
  brdfkit-u3v-sim.xml: the GenICam (GenApi 1.1) description of brdfkit's simulated USB3 Vision
  camera (acquisition/src/camera_sim*.cpp, docs/camera.md "GenICam XML"). Feature names follow
  the GenICam SFNC; every register below is one the simulator implements at the fixed address
  of docs/camera.md's register table (32-bit little-endian words unless said otherwise), and
  every Min/Max/Inc is what the simulator enforces. The build embeds this file into the
  simulator, which publishes it through the ABRM manifest table (uncompressed XML).
-->
<RegisterDescription
	ModelName="U3V-SIM-1"
	VendorName="brdfkit"
	ToolTip="brdfkit simulated USB3 Vision camera: EMVA 1288 sensor behind a filter wheel"
	StandardNameSpace="None"
	SchemaMajorVersion="1"
	SchemaMinorVersion="1"
	SchemaSubMinorVersion="0"
	MajorVersion="1"
	MinorVersion="0"
	SubMinorVersion="0"
	ProductGuid="5b0c7f3e-2d1a-4e8b-9c61-3f2a7d4e1b01"
	VersionGuid="5b0c7f3e-2d1a-4e8b-9c61-3f2a7d4e1b02"
	xmlns="http://www.genicam.org/GenApi/Version_1_1"
	xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
	xsi:schemaLocation="http://www.genicam.org/GenApi/Version_1_1 http://www.genicam.org/GenApi/GenApiSchema_Version_1_1.xsd">

	<Category Name="Root" NameSpace="Standard">
		<pFeature>DeviceControl</pFeature>
		<pFeature>ImageFormatControl</pFeature>
		<pFeature>AcquisitionControl</pFeature>
		<pFeature>AnalogControl</pFeature>
		<pFeature>FilterWheelControl</pFeature>
		<pFeature>TransportLayerControl</pFeature>
	</Category>

	<!-- Device control: the ABRM strings (64 bytes each, zero padded). -->

	<Category Name="DeviceControl" NameSpace="Standard">
		<pFeature>DeviceVendorName</pFeature>
		<pFeature>DeviceModelName</pFeature>
		<pFeature>DeviceFamilyName</pFeature>
		<pFeature>DeviceVersion</pFeature>
		<pFeature>DeviceManufacturerInfo</pFeature>
		<pFeature>DeviceSerialNumber</pFeature>
		<pFeature>DeviceUserID</pFeature>
		<pFeature>DeviceSFNCVersionMajor</pFeature>
		<pFeature>DeviceSFNCVersionMinor</pFeature>
		<pFeature>DeviceSFNCVersionSubMinor</pFeature>
		<pFeature>DeviceTemperature</pFeature>
	</Category>

	<StringReg Name="DeviceVendorName" NameSpace="Standard">
		<ToolTip>Name of the manufacturer of the device.</ToolTip>
		<Address>0x0004</Address>
		<Length>64</Length>
		<AccessMode>RO</AccessMode>
		<pPort>Device</pPort>
	</StringReg>

	<StringReg Name="DeviceModelName" NameSpace="Standard">
		<ToolTip>Model of the device.</ToolTip>
		<Address>0x0044</Address>
		<Length>64</Length>
		<AccessMode>RO</AccessMode>
		<pPort>Device</pPort>
	</StringReg>

	<StringReg Name="DeviceFamilyName" NameSpace="Standard">
		<ToolTip>Product family of the device.</ToolTip>
		<Address>0x0084</Address>
		<Length>64</Length>
		<AccessMode>RO</AccessMode>
		<pPort>Device</pPort>
	</StringReg>

	<StringReg Name="DeviceVersion" NameSpace="Standard">
		<ToolTip>Version of the device.</ToolTip>
		<Address>0x00C4</Address>
		<Length>64</Length>
		<AccessMode>RO</AccessMode>
		<pPort>Device</pPort>
	</StringReg>

	<StringReg Name="DeviceManufacturerInfo" NameSpace="Standard">
		<ToolTip>What the simulator models.</ToolTip>
		<Address>0x0104</Address>
		<Length>64</Length>
		<AccessMode>RO</AccessMode>
		<pPort>Device</pPort>
	</StringReg>

	<StringReg Name="DeviceSerialNumber" NameSpace="Standard">
		<ToolTip>Serial number of the device (as in the USB serial string).</ToolTip>
		<Address>0x0144</Address>
		<Length>64</Length>
		<AccessMode>RO</AccessMode>
		<pPort>Device</pPort>
	</StringReg>

	<!-- The simulator keeps the ABRM read-only (its user-defined name is always empty). -->
	<StringReg Name="DeviceUserID" NameSpace="Standard">
		<ToolTip>User-programmable device identifier (read-only and empty in the simulator).</ToolTip>
		<Address>0x0184</Address>
		<Length>64</Length>
		<AccessMode>RO</AccessMode>
		<pPort>Device</pPort>
	</StringReg>

	<Integer Name="DeviceSFNCVersionMajor" NameSpace="Standard">
		<ToolTip>Major version of the SFNC this description follows.</ToolTip>
		<Value>2</Value>
	</Integer>

	<Integer Name="DeviceSFNCVersionMinor" NameSpace="Standard">
		<ToolTip>Minor version of the SFNC this description follows.</ToolTip>
		<Value>7</Value>
	</Integer>

	<Integer Name="DeviceSFNCVersionSubMinor" NameSpace="Standard">
		<ToolTip>Sub-minor version of the SFNC this description follows.</ToolTip>
		<Value>0</Value>
	</Integer>

	<!-- The register holds milli-degrees Celsius, signed. -->
	<SwissKnife Name="DeviceTemperature" NameSpace="Standard">
		<ToolTip>Sensor temperature, degrees Celsius (it rises while acquiring).</ToolTip>
		<pVariable Name="MILLI">DeviceTemperatureReg</pVariable>
		<Formula>MILLI / 1000</Formula>
		<Unit>C</Unit>
	</SwissKnife>

	<IntReg Name="DeviceTemperatureReg" NameSpace="Custom">
		<Address>0x10040</Address>
		<Length>4</Length>
		<AccessMode>RO</AccessMode>
		<pPort>Device</pPort>
		<Cachable>NoCache</Cachable>
		<Sign>Signed</Sign>
		<Endianess>LittleEndian</Endianess>
	</IntReg>

	<!-- Image format control. Sizes and offsets are locked while acquiring (ACCESS_DENIED). -->

	<Category Name="ImageFormatControl" NameSpace="Standard">
		<pFeature>SensorWidth</pFeature>
		<pFeature>SensorHeight</pFeature>
		<pFeature>WidthMax</pFeature>
		<pFeature>HeightMax</pFeature>
		<pFeature>Width</pFeature>
		<pFeature>Height</pFeature>
		<pFeature>OffsetX</pFeature>
		<pFeature>OffsetY</pFeature>
		<pFeature>PixelFormat</pFeature>
	</Category>

	<Integer Name="SensorWidth" NameSpace="Standard">
		<ToolTip>Effective width of the sensor, pixels.</ToolTip>
		<pValue>SensorWidthReg</pValue>
	</Integer>

	<IntReg Name="SensorWidthReg" NameSpace="Custom">
		<Address>0x10030</Address>
		<Length>4</Length>
		<AccessMode>RO</AccessMode>
		<pPort>Device</pPort>
		<Sign>Unsigned</Sign>
		<Endianess>LittleEndian</Endianess>
	</IntReg>

	<Integer Name="SensorHeight" NameSpace="Standard">
		<ToolTip>Effective height of the sensor, pixels.</ToolTip>
		<pValue>SensorHeightReg</pValue>
	</Integer>

	<IntReg Name="SensorHeightReg" NameSpace="Custom">
		<Address>0x10034</Address>
		<Length>4</Length>
		<AccessMode>RO</AccessMode>
		<pPort>Device</pPort>
		<Sign>Unsigned</Sign>
		<Endianess>LittleEndian</Endianess>
	</IntReg>

	<!-- The simulator requires OffsetX + Width <= SensorWidth (and the same vertically). -->
	<IntSwissKnife Name="WidthMax" NameSpace="Standard">
		<ToolTip>Largest Width at the current OffsetX, pixels.</ToolTip>
		<pVariable Name="SENSOR">SensorWidth</pVariable>
		<pVariable Name="OFFSET">OffsetXReg</pVariable>
		<Formula>SENSOR - OFFSET</Formula>
	</IntSwissKnife>

	<IntSwissKnife Name="HeightMax" NameSpace="Standard">
		<ToolTip>Largest Height at the current OffsetY, pixels.</ToolTip>
		<pVariable Name="SENSOR">SensorHeight</pVariable>
		<pVariable Name="OFFSET">OffsetYReg</pVariable>
		<Formula>SENSOR - OFFSET</Formula>
	</IntSwissKnife>

	<IntSwissKnife Name="OffsetXMax" NameSpace="Custom">
		<pVariable Name="SENSOR">SensorWidth</pVariable>
		<pVariable Name="SIZE">WidthReg</pVariable>
		<Formula>SENSOR - SIZE</Formula>
	</IntSwissKnife>

	<IntSwissKnife Name="OffsetYMax" NameSpace="Custom">
		<pVariable Name="SENSOR">SensorHeight</pVariable>
		<pVariable Name="SIZE">HeightReg</pVariable>
		<Formula>SENSOR - SIZE</Formula>
	</IntSwissKnife>

	<Integer Name="Width" NameSpace="Standard">
		<ToolTip>Width of the image (region of interest), pixels.</ToolTip>
		<pValue>WidthReg</pValue>
		<Min>8</Min>
		<pMax>WidthMax</pMax>
		<Inc>1</Inc>
	</Integer>

	<IntReg Name="WidthReg" NameSpace="Custom">
		<Address>0x10020</Address>
		<Length>4</Length>
		<AccessMode>RW</AccessMode>
		<pPort>Device</pPort>
		<Cachable>NoCache</Cachable>
		<Sign>Unsigned</Sign>
		<Endianess>LittleEndian</Endianess>
	</IntReg>

	<Integer Name="Height" NameSpace="Standard">
		<ToolTip>Height of the image (region of interest), pixels.</ToolTip>
		<pValue>HeightReg</pValue>
		<Min>8</Min>
		<pMax>HeightMax</pMax>
		<Inc>1</Inc>
	</Integer>

	<IntReg Name="HeightReg" NameSpace="Custom">
		<Address>0x10024</Address>
		<Length>4</Length>
		<AccessMode>RW</AccessMode>
		<pPort>Device</pPort>
		<Cachable>NoCache</Cachable>
		<Sign>Unsigned</Sign>
		<Endianess>LittleEndian</Endianess>
	</IntReg>

	<Integer Name="OffsetX" NameSpace="Standard">
		<ToolTip>Horizontal offset of the region of interest from the sensor origin, pixels.</ToolTip>
		<pValue>OffsetXReg</pValue>
		<Min>0</Min>
		<pMax>OffsetXMax</pMax>
		<Inc>1</Inc>
	</Integer>

	<IntReg Name="OffsetXReg" NameSpace="Custom">
		<Address>0x10028</Address>
		<Length>4</Length>
		<AccessMode>RW</AccessMode>
		<pPort>Device</pPort>
		<Cachable>NoCache</Cachable>
		<Sign>Unsigned</Sign>
		<Endianess>LittleEndian</Endianess>
	</IntReg>

	<Integer Name="OffsetY" NameSpace="Standard">
		<ToolTip>Vertical offset of the region of interest from the sensor origin, pixels.</ToolTip>
		<pValue>OffsetYReg</pValue>
		<Min>0</Min>
		<pMax>OffsetYMax</pMax>
		<Inc>1</Inc>
	</Integer>

	<IntReg Name="OffsetYReg" NameSpace="Custom">
		<Address>0x1002C</Address>
		<Length>4</Length>
		<AccessMode>RW</AccessMode>
		<pPort>Device</pPort>
		<Cachable>NoCache</Cachable>
		<Sign>Unsigned</Sign>
		<Endianess>LittleEndian</Endianess>
	</IntReg>

	<!-- PFNC codes. The ADC has 12 bits: Mono16 is the code shifted left by 4, Mono8 right by 4. -->
	<Enumeration Name="PixelFormat" NameSpace="Standard">
		<ToolTip>Format of the pixels in the payload (docs/camera.md, "Pixel formats").</ToolTip>
		<EnumEntry Name="Mono8" NameSpace="Standard">
			<Value>0x01080001</Value>
		</EnumEntry>
		<EnumEntry Name="Mono12" NameSpace="Standard">
			<Value>0x01100005</Value>
		</EnumEntry>
		<EnumEntry Name="Mono16" NameSpace="Standard">
			<Value>0x01100007</Value>
		</EnumEntry>
		<pValue>PixelFormatReg</pValue>
	</Enumeration>

	<IntReg Name="PixelFormatReg" NameSpace="Custom">
		<Address>0x10018</Address>
		<Length>4</Length>
		<AccessMode>RW</AccessMode>
		<pPort>Device</pPort>
		<Cachable>NoCache</Cachable>
		<Sign>Unsigned</Sign>
		<Endianess>LittleEndian</Endianess>
	</IntReg>

	<!-- Acquisition control. -->

	<Category Name="AcquisitionControl" NameSpace="Standard">
		<pFeature>AcquisitionMode</pFeature>
		<pFeature>AcquisitionStart</pFeature>
		<pFeature>AcquisitionStop</pFeature>
		<pFeature>AcquisitionStatus</pFeature>
		<pFeature>ExposureTime</pFeature>
	</Category>

	<!-- The simulator streams until stopped; it has no single- or multi-frame mode. -->
	<Enumeration Name="AcquisitionMode" NameSpace="Standard">
		<ToolTip>Acquisition mode (the simulator only streams continuously).</ToolTip>
		<EnumEntry Name="Continuous" NameSpace="Standard">
			<Value>2</Value>
		</EnumEntry>
		<pValue>AcquisitionModeValue</pValue>
	</Enumeration>

	<Integer Name="AcquisitionModeValue" NameSpace="Custom">
		<Value>2</Value>
		<Min>2</Min>
		<Max>2</Max>
	</Integer>

	<Command Name="AcquisitionStart" NameSpace="Standard">
		<ToolTip>Starts the acquisition; frames are produced as the host reads the stream.</ToolTip>
		<pValue>AcquisitionStartReg</pValue>
		<CommandValue>1</CommandValue>
	</Command>

	<IntReg Name="AcquisitionStartReg" NameSpace="Custom">
		<Address>0x10000</Address>
		<Length>4</Length>
		<AccessMode>WO</AccessMode>
		<pPort>Device</pPort>
		<Cachable>NoCache</Cachable>
		<Sign>Unsigned</Sign>
		<Endianess>LittleEndian</Endianess>
	</IntReg>

	<Command Name="AcquisitionStop" NameSpace="Standard">
		<ToolTip>Stops the acquisition; the frame in flight is dropped.</ToolTip>
		<pValue>AcquisitionStopReg</pValue>
		<CommandValue>1</CommandValue>
	</Command>

	<IntReg Name="AcquisitionStopReg" NameSpace="Custom">
		<Address>0x10004</Address>
		<Length>4</Length>
		<AccessMode>WO</AccessMode>
		<pPort>Device</pPort>
		<Cachable>NoCache</Cachable>
		<Sign>Unsigned</Sign>
		<Endianess>LittleEndian</Endianess>
	</IntReg>

	<Boolean Name="AcquisitionStatus" NameSpace="Standard">
		<ToolTip>True while acquiring.</ToolTip>
		<pValue>AcquisitionStatusReg</pValue>
		<OnValue>1</OnValue>
		<OffValue>0</OffValue>
	</Boolean>

	<IntReg Name="AcquisitionStatusReg" NameSpace="Custom">
		<Address>0x10008</Address>
		<Length>4</Length>
		<AccessMode>RO</AccessMode>
		<pPort>Device</pPort>
		<Cachable>NoCache</Cachable>
		<Sign>Unsigned</Sign>
		<Endianess>LittleEndian</Endianess>
	</IntReg>

	<!-- The register counts whole microseconds in [10, 60 000 000]. -->
	<Float Name="ExposureTime" NameSpace="Standard">
		<ToolTip>Exposure time, microseconds (whole microseconds).</ToolTip>
		<pValue>ExposureTimeConverter</pValue>
		<Min>10</Min>
		<Max>60000000</Max>
		<Inc>1</Inc>
		<Unit>us</Unit>
	</Float>

	<Converter Name="ExposureTimeConverter" NameSpace="Custom">
		<FormulaTo>ROUND(FROM)</FormulaTo>
		<FormulaFrom>TO</FormulaFrom>
		<pValue>ExposureTimeReg</pValue>
		<Slope>Increasing</Slope>
	</Converter>

	<IntReg Name="ExposureTimeReg" NameSpace="Custom">
		<Address>0x10010</Address>
		<Length>4</Length>
		<AccessMode>RW</AccessMode>
		<pPort>Device</pPort>
		<Cachable>NoCache</Cachable>
		<Sign>Unsigned</Sign>
		<Endianess>LittleEndian</Endianess>
	</IntReg>

	<!-- Analog control: the register counts 0.01 dB in [0, 2400]; K = K0 * 10^(dB / 20). -->

	<Category Name="AnalogControl" NameSpace="Standard">
		<pFeature>Gain</pFeature>
	</Category>

	<Float Name="Gain" NameSpace="Standard">
		<ToolTip>Analog gain, dB (steps of 0.01 dB).</ToolTip>
		<pValue>GainConverter</pValue>
		<Min>0</Min>
		<Max>24</Max>
		<Inc>0.01</Inc>
		<Unit>dB</Unit>
	</Float>

	<Converter Name="GainConverter" NameSpace="Custom">
		<FormulaTo>ROUND(FROM * 100)</FormulaTo>
		<FormulaFrom>TO / 100</FormulaFrom>
		<pValue>GainReg</pValue>
		<Slope>Increasing</Slope>
	</Converter>

	<IntReg Name="GainReg" NameSpace="Custom">
		<Address>0x10014</Address>
		<Length>4</Length>
		<AccessMode>RW</AccessMode>
		<pPort>Device</pPort>
		<Cachable>NoCache</Cachable>
		<Sign>Unsigned</Sign>
		<Endianess>LittleEndian</Endianess>
	</IntReg>

	<!-- The filter wheel (vendor feature): 150 ms per slot, the device answers PENDING_ACK. -->

	<Category Name="FilterWheelControl" NameSpace="Custom">
		<pFeature>FilterSelect</pFeature>
	</Category>

	<Enumeration Name="FilterSelect" NameSpace="Custom">
		<ToolTip>Filter in front of the monochrome sensor (docs/camera.md, "Colour: a filter wheel").</ToolTip>
		<EnumEntry Name="Clear" NameSpace="Custom">
			<Value>0</Value>
		</EnumEntry>
		<EnumEntry Name="Red" NameSpace="Custom">
			<Value>1</Value>
		</EnumEntry>
		<EnumEntry Name="Green" NameSpace="Custom">
			<Value>2</Value>
		</EnumEntry>
		<EnumEntry Name="Blue" NameSpace="Custom">
			<Value>3</Value>
		</EnumEntry>
		<pValue>FilterSelectReg</pValue>
	</Enumeration>

	<IntReg Name="FilterSelectReg" NameSpace="Custom">
		<Address>0x10050</Address>
		<Length>4</Length>
		<AccessMode>RW</AccessMode>
		<pPort>Device</pPort>
		<Cachable>NoCache</Cachable>
		<Sign>Unsigned</Sign>
		<Endianess>LittleEndian</Endianess>
	</IntReg>

	<!-- Transport layer: what a U3V host needs to size its buffers and lock the stream set-up. -->

	<Category Name="TransportLayerControl" NameSpace="Standard">
		<pFeature>PayloadSize</pFeature>
		<pFeature>TLParamsLocked</pFeature>
	</Category>

	<!-- SIRM required payload size (SIRM at 0x2000, +0x08, u64). -->
	<Integer Name="PayloadSize" NameSpace="Standard">
		<ToolTip>Bytes of image data per frame: Width x Height x bytes per pixel.</ToolTip>
		<pValue>PayloadSizeReg</pValue>
	</Integer>

	<IntReg Name="PayloadSizeReg" NameSpace="Custom">
		<Address>0x2008</Address>
		<Length>8</Length>
		<AccessMode>RO</AccessMode>
		<pPort>Device</pPort>
		<Cachable>NoCache</Cachable>
		<Sign>Unsigned</Sign>
		<Endianess>LittleEndian</Endianess>
	</IntReg>

	<!-- Hosts set it while streaming; the simulator itself locks ROI and format while acquiring. -->
	<Integer Name="TLParamsLocked" NameSpace="Standard">
		<ToolTip>Set by the host while streaming (transport layer parameters locked).</ToolTip>
		<Value>0</Value>
		<Min>0</Min>
		<Max>1</Max>
	</Integer>

	<Port Name="Device" NameSpace="Standard">
		<ToolTip>The device's register space (GenCP READMEM/WRITEMEM over the U3V control channel).</ToolTip>
	</Port>

</RegisterDescription>
